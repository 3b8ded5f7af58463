"""Ancestry (``vpasm info --slice``): the instructions and components an output component
depends on (vpasm.asm.slicing), checked by hand on the lecture program and, on generated
programs, by running only the slice: the sliced components come out the same bits."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from strategies import programs

import vpasm
from vpasm.asm import slicing
from vpasm.asm.ir import Program, RegFile
from vpasm.asm.isa import OUTPUT_NAMES, Version
from vpasm.cli.main import main
from vpasm.verify.crosscheck import random_inputs

LECTURE = Path(__file__).resolve().parent.parent / "programs" / "lecture_lighting.vp"


def test_lecture_col0_x() -> None:
    """o[COL0].x = c[36].x * R2.z + R3.x; R3.x = c[35].x * R2.y + c[35].y; R2.yz from LIT,
    which reads R1.x, R1.y, R1.w; those from the normal's DP3s and the power's MOV. The
    transform's DP4s do not contribute."""
    program = vpasm.parse(LECTURE.read_text())
    masks = slicing.slice_masks(program, {OUTPUT_NAMES.index("COL0"): "x"})
    assert masks == ["", "", "", "", "x", "y", "z", "x", "y", "w", "yz", "x", "x"]
    assert slicing.slice_masks(program, {0: "y"}) == ["", "y", *[""] * 11]


def test_parse_target() -> None:
    assert slicing.parse_target("o[COL0].x") == (1, "x")
    assert slicing.parse_target("tex0.zx") == (7, "xz")
    assert slicing.parse_target("o[HPOS]") == (0, "xyzw")
    for bad in ("o[FOO].x", "c[3].x", "o[COL0].q", ""):
        with pytest.raises(vpasm.InputError, match="no output component"):
            slicing.parse_target(bad)


def _sliced(program: Program, target: int, comps: str) -> Program:
    """Only the slice: its instructions, each narrowed to its contributing components."""
    masks = slicing.slice_masks(program, {target: comps})
    body = tuple(replace(i, dst=replace(i.dst, mask=m))
                 for i, m in zip(program.instructions, masks, strict=True) if m)
    return replace(program, instructions=body)


WRITING = programs(versions=(Version.VP10, Version.VP11)).filter(
    lambda p: any(i.dst.file is RegFile.OUTPUT for i in p.instructions))


@given(WRITING, st.data(), st.integers(0, 2**20))
def test_the_slice_alone_computes_the_component(program: Program, data: st.DataObject,
                                                seed: int) -> None:
    written = sorted({i.dst.index for i in program.instructions
                      if i.dst.file is RegFile.OUTPUT})
    target = data.draw(st.sampled_from(written))
    comps = data.draw(st.sampled_from(["x", "y", "z", "w", "xz", "xyzw"]))
    attrs, consts = random_inputs(program, 8, seed, extremes=True)
    cols = ["xyzw".index(c) for c in comps]
    name = OUTPUT_NAMES[target]
    whole = vpasm.run(program, attrs, consts, outputs=[name], numerics="spec",
                      backend="reference")[name][:, cols]
    part = vpasm.run(_sliced(program, target, comps), attrs, consts, outputs=[name],
                     numerics="spec", backend="reference")[name][:, cols]
    assert np.array_equal(whole.view(np.uint32), part.view(np.uint32))


def test_cli_slice(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["info", str(LECTURE), "--slice", "o[COL0].x", "--json"]) == 0
    got = json.loads(capsys.readouterr().out)["slice"]
    assert got[0] == "line 19: DP3 R0.x, c[4], v[NRML];  (.x)"
    assert got[-1] == "line 27: MAD o[COL0].xyz, c[36], R2.z, R3;  (.x)" and len(got) == 9
    assert main(["info", str(LECTURE), "--slice", "HPOS.x", "--slice", "o[HPOS].w"]) == 0
    text = capsys.readouterr().out
    assert "line 15: DP4 o[HPOS].x, c[0], v[OPOS];  (.x)" in text
    assert "line 18: DP4 o[HPOS].w, c[3], v[OPOS];  (.w)" in text and "line 16" not in text
    assert main(["info", str(LECTURE), "--slice", "o[COL9].x"]) == 2
    assert "vpasm: error: 'o[COL9].x' is no output component" in capsys.readouterr().err
    state = LECTURE.parent / "state_normalize.vp"
    assert main(["info", str(state), "--slice", "o[HPOS]"]) == 2
    assert "state program writes no o[] registers" in capsys.readouterr().err
