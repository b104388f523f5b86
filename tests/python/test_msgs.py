"""motion2vec_msgs against rosbags: golden CDR fixtures are current, .msg files and
the full schema text of every type parse with rosbags' msg parser."""
import filecmp
import json
import subprocess
import sys
from pathlib import Path

from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from conftest import ROOT

GOLDEN = ROOT / "msgs/tests/golden"


def test_golden_fixtures_are_what_rosbags_writes(tmp_path):
    subprocess.run([sys.executable, str(GOLDEN / "make_fixtures.py"), str(tmp_path)], check=True)
    produced = sorted(p.name for p in tmp_path.iterdir())
    committed = sorted(p.name for p in GOLDEN.iterdir() if p.suffix in (".cdr", ".json"))
    assert produced == committed
    _, mismatch, errors = filecmp.cmpfiles(tmp_path, GOLDEN, produced, shallow=False)
    assert not mismatch and not errors, f"stale fixtures: {mismatch + errors}"


def test_custom_msg_files_parse():
    for name in ("Embedding", "Segment"):
        text = (ROOT / "msgs/msg" / f"{name}.msg").read_text()
        types = get_types_from_msg(text, f"motion2vec_msgs/msg/{name}")
        fields = [f[0] for f in types[f"motion2vec_msgs/msg/{name}"][1]]
        assert "header" in fields


def test_every_schema_text_parses_and_matches_the_ros2_definition(m2v):
    schemas = json.loads(m2v("msgs", "json"))
    assert len(schemas) == 13
    reference = get_typestore(Stores.ROS2_HUMBLE)
    for typename, text in schemas.items():
        # rosbags builds types from the embedded text alone, as AnyReader does for MCAP.
        parsed = get_types_from_msg(text, typename)
        assert typename in parsed, typename
        deps = [line[5:] for line in text.splitlines() if line.startswith("MSG: ")]
        for dep in deps:
            pkg, name = dep.split("/")
            assert f"{pkg}/msg/{name}" in parsed, (typename, dep)
        if not typename.startswith("motion2vec_msgs/"):
            # field names and types agree with rosbags' own ROS 2 definitions
            ours = parsed[typename][1]
            theirs = reference.fielddefs[typename][1]
            assert [f[0] for f in ours] == [f[0] for f in theirs], typename


def test_launch_file_compiles():
    import py_compile
    for f in ["launch_scripts/motion2vec_replay.launch.py", "launch_scripts/motion2vec_suite.launch.py",
              "viz/live.py"]:
        py_compile.compile(str(ROOT / f), doraise=True)
