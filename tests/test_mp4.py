"""``quadcbf animate --format mp4`` writes a playable MP4 of the frames it says (issue 11).

Needs an ffmpeg: imageio-ffmpeg's (in the ``dev`` extra) or one on PATH."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from quadcbf.cli import main
from quadcbf.figures import ffmpeg_executable
from quadcbf.figures import frame_indices
from quadcbf.results.log import RunLog

imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
pytestmark = pytest.mark.skipif(ffmpeg_executable() is None, reason="needs ffmpeg")


def test_animate_mp4_frames_and_duration(tmp_path: Path,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    run = tmp_path / "run"
    assert main(["run", "tuned", "--set", "duration=1.5", "--out", str(run)]) == 0
    capsys.readouterr()
    fps, max_frames, dpi = 10.0, 40, 30
    out = tmp_path / "flight.mp4"
    assert main(["animate", str(run), "--format", "mp4", "--fps", f"{fps:g}", "--max-frames",
                 str(max_frames), "--dpi", str(dpi), "--width", "8", "--height", "10",
                 "--out", str(out)]) == 0
    said = re.search(r"animation (.+): (\d+) frames at ([\d.]+) fps, ([\d.]+) s",
                     capsys.readouterr().out)
    assert said is not None and Path(said.group(1)) == out
    n_said, secs_said = int(said.group(2)), float(said.group(4))
    # the frames the module draws, counted independently from the log's times
    t = RunLog.load(run / "log.npz")["t"]
    assert n_said == len(frame_indices(t, fps, max_frames)) > 2
    # what the file holds: ffmpeg counts the decoded frames and reads the duration
    n_file, secs_file = imageio_ffmpeg.count_frames_and_secs(str(out))
    assert n_file == n_said
    assert secs_file == pytest.approx(n_said / fps, abs=0.011)  # ffmpeg prints 10 ms steps
    assert secs_said == pytest.approx(n_said / fps, abs=0.005)
    # playable: every frame decodes, at the size asked (8 x 10 in at 30 dpi, padded even)
    reader = imageio_ffmpeg.read_frames(str(out))
    meta = next(reader)
    assert tuple(meta["size"]) == (240, 300)
    frames = [np.frombuffer(f, dtype=np.uint8) for f in reader]
    assert len(frames) == n_file
    assert all(f.size == 240 * 300 * 3 for f in frames)
    assert len({f.tobytes() for f in frames}) > 1  # the vehicle moves: not one still image
