"""`rewardbias render --format png|svg` and `rewardbias witness`: the PNG decodes to minigrid
3.2.0's own frame of the same layout, byte for byte; every SVG parses as XML; the witness
pictures draw the trajectory with its cycle; bad input exits 2 with a message."""

from __future__ import annotations

import json
import os
import struct
import subprocess
import warnings
import xml.etree.ElementTree as ET
import zlib

import gymnasium as gym
import numpy as np
import pytest

import rewardbias
from conftest import rewardbias_bin

if os.environ.get("REWARDBIAS_REQUIRE_MINIGRID"):
    import minigrid  # noqa: F401
else:
    pytest.importorskip("minigrid", reason="pip install minigrid==3.2.0 (scripts/test-all does)")

warnings.simplefilter("ignore")
SVG = "{http://www.w3.org/2000/svg}"


def decode_png(data: bytes) -> np.ndarray:
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, idat, w, h = 8, b"", 0, 0
    while pos < len(data):
        (n,) = struct.unpack(">I", data[pos:pos + 4])
        kind, body = data[pos + 4:pos + 8], data[pos + 8:pos + 8 + n]
        (crc,) = struct.unpack(">I", data[pos + 8 + n:pos + 12 + n])
        assert crc == zlib.crc32(kind + body), kind
        if kind == b"IHDR":
            w, h = struct.unpack(">II", body[:8])
            assert body[8:10] == b"\x08\x02", "8-bit RGB"
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    raw = np.frombuffer(zlib.decompress(idat), dtype=np.uint8).reshape(h, w * 3 + 1)
    assert (raw[:, 0] == 0).all(), "no filter"
    return raw[:, 1:].reshape(h, w, 3)


@pytest.mark.parametrize("task", rewardbias.TASKS)
def test_render_png_is_minigrids_frame(task, tmp_path):
    out = tmp_path / "f.png"
    for seed, tile in ((0, 32), (17, 9)):
        subprocess.run([rewardbias_bin(), "render", "--env", task, "--seed", str(seed), "--format", "png",
                        "--tile-size", str(tile), "-o", str(out)], check=True)
        ref = gym.make(task).unwrapped
        ref.reset(seed=seed)
        assert np.array_equal(decode_png(out.read_bytes()), ref.get_frame(tile_size=tile)), (task, seed)


@pytest.mark.parametrize("variant", ["reference", "paper"])
def test_render_svg_parses(variant):
    for task in rewardbias.TASKS:
        out = subprocess.run([rewardbias_bin(), "render", "--env", task, "--seed", "3", "--variant", variant,
                              "--format", "svg"], check=True, capture_output=True).stdout
        root = ET.fromstring(out)
        assert root.tag == SVG + "svg"
        assert len(root.findall(SVG + "polygon")) == 1  # the agent


def test_witness_svgs_parse_and_show_the_cycle(tmp_path):
    report = tmp_path / "v.json"
    with report.open("w") as f:
        subprocess.run([rewardbias_bin(), "verify", "--gamma", "99/100", "--env", "doorkey", "--env", "empty",
                        "--reward", "neutral", "--reward", "positive", "--format", "json"], check=True, stdout=f)
    rows = json.loads(report.read_text())["rows"]
    with_witness = [r for r in rows if r.get("witness")]
    assert with_witness, "the neutral and positive rows have looping witnesses"
    out = tmp_path / "w"
    r = subprocess.run([rewardbias_bin(), "witness", str(report), "-o", str(out)], check=True,
                       capture_output=True, text=True)
    files = sorted(out.glob("*.svg"))
    assert len(files) == len(with_witness) and len(r.stdout.splitlines()) == len(files)
    short = {"MiniGrid-DoorKey-6x6-v0": "doorkey", "MiniGrid-Empty-Random-6x6-v0": "empty"}
    by_name = {f"{short[r['env']]}-{r['reward']}.svg": r["witness"] for r in with_witness}
    assert sorted(by_name) == [f.name for f in files]
    for f in files:
        w = by_name[f.name]
        root = ET.parse(f).getroot()
        lines = root.findall(SVG + "polyline")
        looping = w.get("cycle_start") is not None
        # The expert's path (dashed), the way in, and for a loop the closed cycle.
        assert len(lines) == (3 if looping else 2), f.name
        assert lines[0].get("stroke-dasharray")
        if looping:
            pts = lines[-1].get("points").split()
            assert pts[0] == pts[-1], "the cycle is closed"
        assert any("[cycle:" in (t.text or "") for t in root.findall(SVG + "text")) == looping


def test_bad_input_exits_2(tmp_path):
    b = rewardbias_bin()
    r = subprocess.run([b, "render", "--env", "empty", "--seed", "0", "--format", "png"], capture_output=True, text=True)
    assert r.returncode == 2 and "-o FILE.png" in r.stderr
    r = subprocess.run([b, "render", "--env", "empty", "--seed", "0", "--format", "svg", "--tile-size", "300"],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "1 <= tile_size <= 256" in r.stderr
    bad = tmp_path / "bad.json"
    bad.write_text('{"rows": []}')
    r = subprocess.run([b, "witness", str(bad), "-o", str(tmp_path / "o")], capture_output=True, text=True)
    assert r.returncode == 2 and "variant" in r.stderr and "verify --format json" in r.stderr
