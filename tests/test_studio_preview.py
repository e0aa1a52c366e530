"""The studio's preview: rendered in a worker process (the server answers meanwhile), a new edit
ends a stale render, and its composite is the API's render of the same shot."""

import time
import warnings

import numpy as np
import pytest

from shotkit import make_shot

pytest.importorskip("starlette")
with warnings.catch_warnings():
    warnings.simplefilter("ignore", DeprecationWarning)
    from starlette.testclient import TestClient

from qcusd.studio.preview import Preview, preview_stage  # noqa: E402
from qcusd.studio.server import create_app  # noqa: E402

STEPS = ((1, 16, 16), (2, None, None))


def wait(preview, status, generation, timeout=240):
    deadline = time.time() + timeout
    while True:
        s = preview.status()
        if s["generation"] == generation and s["status"] in status:
            return s
        assert time.time() < deadline, s
        time.sleep(0.1)


def test_a_new_edit_ends_the_stale_render_and_the_server_answers_meanwhile(tmp_path):
    shot = make_shot(str(tmp_path / "shot"))
    preview = Preview(shot, steps=STEPS)
    with TestClient(create_app(shot, "t", preview=preview)) as client:
        first = preview.start()
        stale = preview._proc
        assert stale.is_alive()
        t0 = time.time()  # the page's requests while the worker renders
        assert client.get("/api/state", headers={"x-qcusd-token": "t"}).status_code == 200
        assert time.time() - t0 < 10
        preview.schedule(0.05)  # an edit: the running render is stale at once
        assert not stale.is_alive() and preview.status()["status"] == "scheduled"
        done = wait(preview, ("done", "error"), first + 1)
        assert done["status"] == "done" and done["spp"] == len(STEPS), done
        assert {"comp", "shadow.L0", "ao.A", "obj", "changed", "ratio"} <= set(done["aovs"])
        assert done["numbers"]["proportionality_outside"]["min"] == pytest.approx(1.0, abs=1e-3)
        png = client.get("/img/preview/comp", headers={"x-qcusd-token": "t"})
        assert png.status_code == 200 and png.content[:4] == b"\x89PNG"

    # the last pass is the shot's own settings: the API's render of the shot, 8-bit
    from qcusd.api import render_frame
    from qcusd.imageio import encode_8bit, read_image

    path = tmp_path / "comp.png"
    path.write_bytes(preview.image("comp"))
    got = (read_image(str(path), channels=3) * 255 + 0.5).astype(np.uint8)
    # in the plate's own colour, as the preview PNG (FrameOutput.composite is the EXR's scene-linear one)
    want = encode_8bit(render_frame(preview_stage(shot, None, None), spp=2).result.comp[..., :3])
    assert np.array_equal(got, want)
