# Parameters of the suite's three nodes, in ROS 2's parameter-file format, with their
# defaults. Read by motion2vec_suite.launch.py and by `launch_scripts/suite.sh`
# (`m2v suite --params-file`); `-p name:=value` on a node's command line wins over it.
# `model` is left out: each node defaults to this checkout's models/suturing-quick.
# A test parses this file against every node's declared parameters.
/motion2vec/embedder:
  ros__parameters:
    slop_s: 0.0            # pair left/right stamps within this many s (0 = exactly equal)
    rate_hz: 0.0           # embed one pair per 1/rate_hz s of stamp time (0 = the model's rate)
    fusion: mean           # mean | left | right
    when_behind: batch     # batch | newest
    max_batch: 16
    max_queue: 64
    max_image_side: 8192
    missing_camera_s: 3.0
    torch_threads: 0
    # the images: RELIABLE for the replay (lossless); the nodes' own default is BEST_EFFORT,
    # which a sensor-data camera needs (docs/suite.md, "QoS")
    qos_overrides:
      /stereo/left/image_raw:
        subscription: {reliability: reliable, durability: volatile, history: keep_last, depth: 10}
      /stereo/right/image_raw:
        subscription: {reliability: reliable, durability: volatile, history: keep_last, depth: 10}
      /stereo/left/image_raw/compressed:
        subscription: {reliability: reliable, durability: volatile, history: keep_last, depth: 10}
      /stereo/right/image_raw/compressed:
        subscription: {reliability: reliable, durability: volatile, history: keep_last, depth: 10}
      /motion2vec/embedding:
        publisher: {reliability: reliable, durability: volatile, history: keep_last, depth: 10}
/motion2vec/segmenter:
  ros__parameters:
    look_ahead: 0          # future frames per label, 0..=63 (0 = causal)
    max_gap_s: 2.0
    flush_after_s: 1.0
    check_model_id: true
/motion2vec/pose:
  ros__parameters:
    surgeon: ""            # "" = the all-surgeon network
    frame_id: ECM_tip
