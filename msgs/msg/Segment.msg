# A surgeme label for one frame (Tanwani et al., ICRA 2020, Sec. III-B).
# Published by the segmenter node on /motion2vec/segment, and as ground truth
# (confidence 1, future_frames 0) by the bag player on /jigsaws/gesture.

# Stamp of the frame the label applies to.
std_msgs/Header header

# Index of that frame in the embedded stream (0-based).
uint64 frame_index

# Index of the label in the model's class list (0 = IDLE for the paper's 11 suturing classes).
int32 label_index

# Surgeme name, e.g. PUSH-N-T.
string surgeme

# JIGSAWS gesture code, e.g. G3 (IDLE for frames outside every gesture).
string gesture

# Probability of label_index, in [0, 1].
float32 confidence

# Per-class probabilities, in the model's class order (empty for ground truth).
float32[] probabilities

# How many frames after frame_index the model had seen when it chose this label
# (0 for a causal decision; up to window_frames - 1 for the biLSTM's window).
uint32 future_frames
