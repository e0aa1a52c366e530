"""`qcusd nuke SHOT FRAME.exr` writes a .nk whose tree is built from the EXR's own layers: the
script is parsed (nodes, knobs, the node stack's connections) and checked against the channel
list OpenImageIO reads from the file — for the EXR `qcusd render` writes today (comp.*,
shadow.L0) and for the layout with the composite unprefixed and lights by name (R, G, B, A,
Z, shadow.Sun …)."""

from __future__ import annotations

import os
import re

import numpy as np
import OpenImageIO as oiio
import pytest

from qcusd.cli import main
from qcusd.imageio import write_exr
from qcusd.nuke_script import nuke_channel

from shotkit import H, W, make_shot


def exr_channels(path: str) -> list[str]:
    """Every part's channel names, as OpenImageIO reads them (the truth the script must follow)."""
    inp = oiio.ImageInput.open(path)
    names, sub = [], 0
    while inp.seek_subimage(sub, 0):
        names += list(inp.spec().channelnames)
        sub += 1
    inp.close()
    return names


def parse_nk(text: str) -> tuple[dict[str, dict], list[str]]:
    """Nodes by name ({class, knobs, inputs}) with the inputs Nuke's stack gives them (a node
    pops `inputs` nodes, 1 by default, 0 for a Read; the top of the stack is input 0), and the
    add_layer declarations."""
    nodes: dict[str, dict] = {}
    stack: list[str] = []
    variables: dict[str, str] = {}
    layers: list[str] = []
    lines = iter(text.splitlines())
    for line in lines:
        if not line.strip() or line.startswith("#"):
            continue
        if line.startswith("version "):
            continue
        if line.startswith("add_layer "):
            layers.append(line[len("add_layer "):])
            continue
        m = re.fullmatch(r"set (\w+) \[stack 0\]", line)
        if m:
            variables[m[1]] = stack[-1]
            continue
        m = re.fullmatch(r"push \$(\w+)", line)
        if m:
            stack.append(variables[m[1]])
            continue
        m = re.fullmatch(r"(\w+) \{", line)
        assert m, f"not a node, push or set: {line!r}"
        cls, knobs = m[1], {}
        for knob in lines:
            if knob == "}":
                break
            key, _, value = knob.strip().partition(" ")
            knobs[key] = value
        if cls == "Root":
            nodes["Root"] = {"class": cls, "knobs": knobs, "inputs": []}
            continue
        n = int(knobs.get("inputs", 0 if cls == "Read" else 1))
        inputs = [stack.pop() for _ in range(n)]  # input 0 first
        name = knobs["name"]
        assert name not in nodes
        nodes[name] = {"class": cls, "knobs": knobs, "inputs": inputs}
        stack.append(name)
    return nodes, layers


def shuffle_mappings(node: dict) -> list[tuple[str, str]]:
    """(source channel, target channel) of a Shuffle2's mappings knob."""
    words = node["knobs"]["mappings"].strip('"').split()
    count, rest = int(words[0]), words[1:]
    assert len(rest) == 6 * count
    return [(rest[6 * i], rest[6 * i + 3]) for i in range(count)]


def _nuke(shot, exr, nk, capsys=None) -> int:
    return main(["nuke", shot, exr, "-o", nk])


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    folder = tmp_path_factory.mktemp("nuke")
    shot = make_shot(str(folder / "shot"))
    out = folder / "out"
    assert main(["render", shot, "-o", str(out), "--spp", "1", "-q"]) == 0
    return shot, str(out / "shot.0001.exr")


def test_script_of_a_rendered_frame(rendered, tmp_path):
    shot, exr = rendered
    nk = str(tmp_path / "comp.nk")
    assert _nuke(shot, exr, nk) == 0
    nodes, layers = parse_nk(open(nk).read())
    channels = exr_channels(exr)
    nuke_names = {nuke_channel(c) for c in channels}
    read = nodes["QcusdFrame"]
    assert read["class"] == "Read" and read["knobs"]["file"] == exr and read["inputs"] == []
    assert read["knobs"]["format"] == f'"{W} {H} 0 0 {W} {H} 1 qcusd"'
    comp = nodes["Composite"]
    assert comp["inputs"] == ["QcusdFrame"]
    if "comp.R" in channels:  # the composite as the comp layer: shuffled into rgba
        assert comp["class"] == "Shuffle2" and comp["knobs"]["in1"] == "comp"
        assert shuffle_mappings(comp) == [("comp.red", "rgba.red"), ("comp.green", "rgba.green"),
                                          ("comp.blue", "rgba.blue"), ("comp.alpha", "rgba.alpha")]
    else:  # already the file's RGBA
        assert {"R", "G", "B", "A"} <= set(channels) and comp["class"] == "Dot"
    (light,) = [c for c in channels if c.startswith("shadow.")]  # the shot's one light
    shadows = [n for n in nodes if n.startswith("Shadow_")]
    assert shadows == ["Shadow_Sun"]  # named after its UsdLux prim, whatever the channel's name
    sun = nodes["Shadow_Sun"]
    assert sun["inputs"] == ["QcusdFrame"] and sun["knobs"]["in1"] == "shadow"
    assert shuffle_mappings(sun)[:3] == [(light, f"rgba.{c}") for c in ("red", "green", "blue")]
    for node in [n for n in (comp, sun) if n["class"] == "Shuffle2"]:  # every channel a shuffle reads is in the file
        assert {src for src, _ in shuffle_mappings(node) if src not in ("black", "white")} <= nuke_names
    assert not [n for n in nodes.values() if n["class"] == "Merge2"]  # one light: nothing to merge
    assert nodes["Plate"]["knobs"]["file"] == os.path.join(os.path.dirname(shot), "plate.png")
    declared = {l.strip("{}").split()[0] for l in layers}
    assert declared == {c.split(".")[0] for c in nuke_names} - {"rgba", "depth", "other"}


def test_script_follows_renamed_layers(rendered, tmp_path):
    """The composite unprefixed (Nuke's rgba), depth as Z and lights by name: Read → a Shuffle2
    per light → Merge2 multiplies, from the file's own names."""
    shot, _ = rendered
    exr = str(tmp_path / "renamed.0001.exr")
    ones = np.ones((H, W), np.float32)
    write_exr(exr, {"R": ones, "G": ones, "B": ones, "A": ones, "Z": ones * 1e4, "shadow.Sun": ones * 0.5,
                    "shadow.Key": ones * 0.25, "shadow.Fill": ones, "ao.A": ones},
              compression="zip", full_float=("Z",))
    nk = str(tmp_path / "renamed.nk")
    assert _nuke(shot, exr, nk) == 0
    nodes, layers = parse_nk(open(nk).read())
    channels = exr_channels(exr)
    lights = [c for c in channels if c.startswith("shadow.")]
    assert nodes["Composite"]["class"] == "Dot" and nodes["Composite"]["inputs"] == ["QcusdFrame"]
    shuffles = [n for n, v in nodes.items() if v["class"] == "Shuffle2"]
    assert shuffles == [f"Shadow_{c.split('.')[1]}" for c in lights]  # one per light, the file's order
    for name, channel in zip(shuffles, lights):
        assert nodes[name]["inputs"] == ["QcusdFrame"]
        assert shuffle_mappings(nodes[name])[0] == (channel, "rgba.red")
    merges = {n: v for n, v in nodes.items() if v["class"] == "Merge2"}
    assert all(v["knobs"]["operation"] == "multiply" and len(v["inputs"]) == 2 for v in merges.values())
    # the chain: (Sun × Key) × Fill, ending in "Shadows"
    first, second, third = shuffles
    assert sorted(merges["Shadows_1"]["inputs"]) == sorted([first, second])
    assert sorted(merges["Shadows"]["inputs"]) == sorted(["Shadows_1", third])
    assert "{shadow " + " ".join(lights) + "}" in layers and not any(l.startswith("{depth") for l in layers)


def test_bad_input_writes_nothing(rendered, tmp_path, capsys):
    shot, exr = rendered
    png = tmp_path / "frame.png"
    from qcusd.imageio import write_png

    write_png(str(png), np.zeros((H, W, 3)))
    small = str(tmp_path / "small.exr")
    write_exr(small, {"R": np.ones((4, 4), np.float32)}, compression="zip")
    for args, expect in ([shot, str(png)], "expected an EXR"), ([shot, small], "expected the shot's plate size"), \
                        ([shot, str(tmp_path / "none.exr")], "none.exr"):
        assert main(["nuke", *args, "-o", str(tmp_path / "x.nk")]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("qcusd: error: ") and expect in err[0], err
    assert not os.path.exists(tmp_path / "x.nk")
