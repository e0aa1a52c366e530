"""Frame expressions, ``qcusd eval`` (PSNR against analytic values), and ``qcusd render``'s
bad-input contract (one line, exit 2, nothing written)."""

from __future__ import annotations

import math
import os
import subprocess
import sys

import numpy as np
import pytest
from shotkit import make_shot

from qcusd.cli import main
from qcusd.evaluate import changed_region, evaluate, psnr
from qcusd.exceptions import QcusdError
from qcusd.frames import frame_label, parse_frames
from qcusd.imageio import write_png


@pytest.mark.parametrize("expr, frames", [
    ("7", [7.0]),
    ("1-4", [1.0, 2.0, 3.0, 4.0]),
    ("1-10x4", [1.0, 5.0, 9.0]),
    ("1,3,3,2", [1.0, 3.0, 2.0]),
    ("1-3,10-12x2", [1.0, 2.0, 3.0, 10.0, 12.0]),
])
def test_parse_frames(expr, frames):
    assert parse_frames(expr) == frames


@pytest.mark.parametrize("expr", ["", "a-b", "5-1", "1-5x0", "1--2"])
def test_parse_frames_rejects(expr):
    with pytest.raises(QcusdError, match="--frames"):
        parse_frames(expr)


def test_frame_label():
    assert frame_label(1.0) == "0001" and frame_label(240) == "0240" and frame_label(1.5) == "0001.500"


def test_psnr_analytic():
    a = np.zeros((10, 10, 3))
    b = np.full((10, 10, 3), 0.1)
    assert psnr(a, b) == pytest.approx(20.0)  # MSE 0.01 -> 10 log10(1/0.01)
    assert psnr(a, a) == math.inf
    mask = np.zeros((10, 10), bool)
    mask[:2] = True
    c = a.copy()
    c[:2] = 0.5
    assert psnr(c, a, mask) == pytest.approx(10 * math.log10(1 / 0.25))


def test_changed_region_and_baselines():
    plate = np.full((20, 20, 3), 0.5)
    truth = plate.copy()
    truth[5:8, 5:8] = 0.2  # a shadow
    obj = np.zeros((20, 20), bool)
    obj[12:15, 12:15] = True
    truth[obj] = 0.9
    region = changed_region(truth, plate, obj)
    assert region[5:8, 5:8].all() and region[3, 3] and not region[0, 0]
    res = evaluate(truth, truth, plate, obj)
    assert res.row("composite").psnr_changed == math.inf
    paste = res.row("paste")
    assert paste.psnr_changed < math.inf and res.row("plate").psnr_changed < paste.psnr_changed


def test_eval_command(tmp_path, capsys):
    plate = np.full((16, 16, 3), 0.5)
    truth = plate.copy()
    truth[4:8, 4:8] = 0.25
    for name, img in (("p.png", plate), ("t.png", truth), ("c.png", truth)):
        write_png(str(tmp_path / name), img)
    code = main(["eval", str(tmp_path / "c.png"), str(tmp_path / "t.png"), str(tmp_path / "p.png")])
    out = capsys.readouterr().out
    assert code == 0 and "composite" in out and "inf" in out


def test_eval_size_mismatch_is_a_clear_error(tmp_path, capsys):
    write_png(str(tmp_path / "a.png"), np.zeros((8, 8, 3)))
    write_png(str(tmp_path / "b.png"), np.zeros((9, 8, 3)))
    code = main(["eval", str(tmp_path / "b.png"), str(tmp_path / "a.png"), str(tmp_path / "a.png")])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("qcusd: error: ") and "b.png" in err


def test_render_bad_shot_writes_nothing(tmp_path, capsys):
    shot = make_shot(str(tmp_path / "shot"))
    os.remove(os.path.join(os.path.dirname(shot), "plate.png"))
    out_dir = tmp_path / "out"
    code = main(["render", shot, "-o", str(out_dir)])
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith("qcusd: error: </Shot/Plate>.qc:file") and len(err.strip().splitlines()) == 1
    assert not out_dir.exists()


def test_render_bad_frames_and_compression(tmp_path, capsys):
    shot = make_shot(str(tmp_path / "shot"))
    assert main(["render", shot, "-o", str(tmp_path / "o"), "--frames", "9-1"]) == 2
    assert main(["render", shot, "-o", str(tmp_path / "o"), "--compression", "jpeg"]) == 2
    err = capsys.readouterr().err
    assert "--frames" in err and "--compression" in err
    assert not (tmp_path / "o").exists()


def test_usage_error_is_exit_2():
    run = subprocess.run([sys.executable, "-m", "qcusd", "render"], capture_output=True, text=True)
    assert run.returncode == 2 and "qcusd: error:" in run.stderr


def test_render_frames_outside_the_shot_range(tmp_path, capsys):
    shot = make_shot(str(tmp_path / "shot"))
    from shotkit import edit

    stage = edit(shot)
    stage.SetStartTimeCode(1)
    stage.SetEndTimeCode(3)
    stage.GetRootLayer().Save()
    assert main(["render", shot, "-o", str(tmp_path / "o"), "--frames", "2,99"]) == 2
    err = capsys.readouterr().err
    assert "99 outside the shot's frames 1-3" in err
    assert not (tmp_path / "o").exists()


def test_eval_reads_a_qcusd_exrs_comp_layer_by_name(tmp_path):
    from qcusd.evaluate import _load_rgb
    from qcusd.imageio import write_exr

    exr = str(tmp_path / "f.exr")
    z = np.zeros((4, 5), np.float32)
    write_exr(exr, {"obj.R": z, "obj.G": z, "obj.B": z, "comp.R": z + 0.5, "comp.G": z + 0.25, "comp.B": z + 1},
              compression="zip")
    assert np.allclose(_load_rgb(exr)[0, 0], [0.5, 0.25, 1.0])


def test_a_closed_output_pipe_ends_quietly_without_a_traceback(tmp_path):
    """`qcusd eval … | head -0`: the reader is gone before qcusd writes; no traceback."""
    import subprocess
    import sys as _sys

    import numpy as np

    from qcusd.imageio import write_png

    img = tmp_path / "a.png"
    write_png(str(img), np.full((8, 8, 3), 0.5))
    read, write = os.pipe()
    os.close(read)  # nobody will read qcusd's output
    p = subprocess.run([_sys.executable, "-m", "qcusd", "eval", str(img), str(img), str(img)],
                       stdout=write, stderr=subprocess.PIPE, text=True, cwd=str(tmp_path))
    os.close(write)
    assert "Traceback" not in p.stderr, p.stderr
    assert p.returncode == 141
