"""The shipped checkpoint as the README uses it: its Python example runs as written, and the
demo command binds to this machine only unless told otherwise."""
import re

import numpy as np

from tests.conftest import REPO


def test_readme_python_example_runs(shipped_model, tmp_path, monkeypatch):
    readme = (REPO / "README.md").read_text()
    block = re.search(r"```python\n(import ems\n.*?)```", readme, re.S).group(1)
    monkeypatch.chdir(tmp_path)
    scope = {}
    monkeypatch.delenv("EMS_CHECKPOINT", raising=False)
    exec(compile(block, "README.md", "exec"), scope)  # from another folder: the shipped model is found
    motion, edited = scope["motion"], scope["edited"]
    assert [s.text for s in motion.segments] == ["walks forward", "waves with the left hand"]
    assert edited.segments[1].text == "raises the right hand" and abs(edited.duration - 5.5) < 0.1
    # the first action is untouched by editing the second (outside its connection window)
    P = shipped_model.cfg.window
    keep = int(round(3.0 * motion.fps)) - P
    np.testing.assert_array_equal(edited.joints[:keep], motion.joints[:keep])
    assert (tmp_path / "walk.bvh").is_file() and (tmp_path / "walk.mp4").is_file()


def test_demo_command_defaults_to_localhost():
    from ems.cli import build_parser

    args = build_parser().parse_args(["demo"])
    assert (args.host, args.port, args.share) == ("127.0.0.1", 7860, False)
    assert build_parser().parse_args(["demo", "--host", "0.0.0.0", "--share"]).share
