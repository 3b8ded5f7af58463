"""``vpasm fmt --to``: every program printed in every dialect reads back as the same IR
(hypothesis, over tests/strategies.py's generated programs made expressible in the dialect),
and the nv2a-vsh text of a generated program, paired or not, assembles with nv2a-vsh to the
words ``vpasm encode`` gives for it."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from nv2a_vsh.assemble import assemble
from strategies import floats32, programs

import vpasm
from vpasm.asm import nv2a
from vpasm.asm.dialects import format_as
from vpasm.asm.errors import InputError
from vpasm.asm.ir import Instruction, Program, RegFile
from vpasm.asm.isa import OUTPUT_INDEX, Version
from vpasm.asm.nv2a.layout import ATTRIBUTE_MAPS, ILU_OPS, MAC_OPS
from vpasm.asm.nv2a.pairing import pair_slots
from vpasm.asm.nv2a.slots import conflict, reads, writes
from vpasm.cli.main import main

ROOT = Path(__file__).resolve().parent.parent
NXDK = sorted(ATTRIBUTE_MAPS["nxdk"])
BFC = {OUTPUT_INDEX["BFC0"]: OUTPUT_INDEX["COL0"], OUTPUT_INDEX["BFC1"]: OUTPUT_INDEX["COL1"]}
TEX4 = OUTPUT_INDEX["TEX4"]


def _outputs(p: Program, table: dict[int, int]) -> Program:
    body = tuple(replace(i, dst=replace(i.dst, index=table.get(i.dst.index, i.dst.index)))
                 if i.dst.file is RegFile.OUTPUT else i for i in p.instructions)
    return replace(p, instructions=body)


def for_d3d(p: Program) -> Program:
    """What vs.1.1 / xvs.1.1 / xvss.1.1 can say: VP1.0's outputs have no oB0/oB1, the Xbox's
    have oT0..oT3 only (o[TEX4+k] -> o[TEXk])."""
    if p.version is Version.VP10:
        return _outputs(p, BFC)
    return _outputs(p, {TEX4 + k: TEX4 - 4 + k for k in range(4)})


def for_vsh(p: Program) -> Program:
    """What nv2a-vsh can say: o[TEX0..3] and the inputs of the nxdk map."""
    p = _outputs(p, {TEX4 + k: TEX4 - 4 + k for k in range(4)})
    body = []
    for ins in p.instructions:
        srcs = tuple(replace(s, index=NXDK[s.index % len(NXDK)])
                     if s.file is RegFile.ATTRIB and s.index not in NXDK else s
                     for s in ins.srcs)
        body.append(replace(ins, srcs=srcs))
    return replace(p, instructions=tuple(body))


D3D = programs(exclude=frozenset({"ABS"})).filter(lambda p: not p.position_invariant).map(
    for_d3d)
VSH = programs(versions=(Version.VP10, Version.VP11), exclude=frozenset({"ABS", "SUB"})
               ).filter(lambda p: not p.position_invariant).map(for_vsh)
DEFINES = st.dictionaries(st.integers(0, 95), st.tuples(*[floats32(extremes=False)] * 4),
                          max_size=4)


@settings(max_examples=300)
@given(programs())
def test_vp_round_trip(p: Program) -> None:
    text, notes = format_as(p, "vp")
    assert vpasm.parse(text) == p and notes == []


@settings(max_examples=300)
@given(D3D, DEFINES)
def test_d3d_round_trip(p: Program, defines: dict[int, tuple[float, ...]]) -> None:
    p = replace(p, defines=tuple(sorted(defines.items())))
    text, _ = format_as(p, "d3d")
    back = vpasm.parse(text)
    assert back == p
    assert back.dialect == {Version.VP10: "vs.1.1", Version.VP11: "xvs.1.1",
                            Version.VSP10: "xvss.1.1"}[p.version]
    # ... and on through the other dialects and back.
    assert vpasm.parse(format_as(back, "vp")[0]) == replace(p, defines=())


@settings(max_examples=300)
@given(VSH)
def test_nv2a_vsh_round_trip_and_words(p: Program) -> None:
    text, _ = format_as(p, "nv2a-vsh")
    back = vpasm.parse(text)
    assert back == replace(p, version=Version.VP11)  # nv2a-vsh has no header: always VP1.1
    peer, problems = assemble(text)
    assert not problems
    assert [tuple(w) for w in nv2a.encode(back).words] == [tuple(w) for w in peer]


def _paired(p: Program) -> Program:
    """``p``'s instructions as vpasm's pairer lays them into slots, each pair as two
    instructions in an order that computes what the slot does, with `Program.pairs`."""
    body: list[Instruction] = []
    pairs: list[int] = []
    for slot in pair_slots(nv2a.lower(p)):
        if not slot.paired:
            body += slot.instructions
            continue
        a, b = slot.mac, slot.ilu
        assert a is not None and b is not None
        if conflict(writes(a), reads(b)):
            a, b = b, a
        pairs.append(len(body))
        body += [a, b]
    return replace(p, version=Version.VP11, instructions=tuple(body), pairs=tuple(pairs))


@settings(max_examples=300)
@given(VSH)
def test_paired_nv2a_vsh_words(p: Program) -> None:
    """Pairs written with '+' read back with their pairing, and nv2a-vsh assembles them to
    the words vpasm encodes (slot by slot as written)."""
    q = _paired(p)
    text, _ = format_as(q, "nv2a-vsh")
    back = vpasm.parse(text)
    assert back == q and back.pairs == q.pairs
    assert text.count(" + ") == len(q.pairs)
    peer, problems = assemble(text)
    assert not problems
    mc = nv2a.encode(back)
    assert [tuple(w) for w in mc.words] == [tuple(w) for w in peer]
    assert len(mc.words) == len(q.instructions) - len(q.pairs)
    for slot in mc.slots:
        if slot.paired:
            assert slot.mac is not None and slot.mac.opcode in MAC_OPS
            assert slot.ilu is not None and slot.ilu.opcode in ILU_OPS


def test_pairing_happens_in_the_generated_body() -> None:
    """The paired test is not vacuous: the pairer pairs something in a typical program."""
    p = vpasm.parse((ROOT / "programs" / "lecture_lighting.vp").read_text())
    assert _paired(p).pairs


@pytest.mark.parametrize(("program", "to", "needle"), [
    ("!!VP1.1\nABS R0, v[0];\nMOV o[HPOS], R0;\nEND\n", "d3d", "ABS has no Direct3D"),
    ("!!VP1.1\nOPTION NV_position_invariant;\nMOV o[COL0], v[0];\nEND\n", "d3d",
     "NV_position_invariant"),
    ("!!VP1.0\nMOV o[HPOS], v[0];\nMOV o[BFC0], v[0];\nEND\n", "d3d", "oB0/oB1"),
    ("!!VP1.1\nMOV o[HPOS], v[0];\nMOV o[TEX6], v[0];\nEND\n", "d3d", "oT0 to oT3"),
    ("!!VSP1.0\nMOV c[0], v[0];\nEND\n", "nv2a-vsh", "state programs"),
    ("!!VP1.1\nSUB o[HPOS], v[0], v[0];\nEND\n", "nv2a-vsh", "SUB has no nv2a-vsh"),
    ("!!VP1.0\nMOV o[HPOS], v[7];\nEND\n", "nv2a-vsh", "nxdk map"),
])
def test_what_a_dialect_cannot_say_is_refused(program: str, to: str, needle: str) -> None:
    with pytest.raises(InputError, match=needle):
        format_as(vpasm.parse(program), to)


def test_fmt_to_keeps_comments_and_reports(tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    src = tmp_path / "p.vsh"
    src.write_text("; the header\nvs.1.1\ndef c5, 1, 2, 3, 4\nmov oPos, v0  ; position\n"
                   "; colour next\nmov oD0, c5\n")
    assert main(["fmt", "--to", "d3d", str(src)]) == 0
    out = capsys.readouterr().out
    assert out == ("; the header\nvs.1.1\ndef c5, 1.0, 2.0, 3.0, 4.0\nmov oPos, v0  ; position"
                   "\n; colour next\nmov oD0, c5\n")
    assert main(["fmt", "--to", "vp", str(src)]) == 0
    captured = capsys.readouterr()
    assert "# position" in captured.out and "# colour next" in captured.out
    assert "application must set c[5] = (1.0, 2.0, 3.0, 4.0)" in captured.err
    assert main(["fmt", "--to", "nv2a-vsh", str(src)]) == 0
    vsh = capsys.readouterr().out
    assert vsh.startswith("// nv2a-vsh\n") and "mov oD0, c101" in vsh
    bad = tmp_path / "abs.vp"
    bad.write_text("!!VP1.1\nABS R0, v[0];\nMOV o[HPOS], R0;\nEND\n")
    assert main(["fmt", "--to", "d3d", str(bad)]) == 2
    assert "cannot write it as d3d: ABS has no Direct3D" in capsys.readouterr().err


def test_fmt_keeps_a_pragma_where_it_was(capsys: pytest.CaptureFixture[str],
                                         tmp_path: Path) -> None:
    src = tmp_path / "p.xvs"
    src.write_text("xvs.1.1\nmov oPos, v0\n#pragma screenspace\nmov oD0, v0\n")
    assert main(["fmt", str(src)]) == 0
    assert capsys.readouterr().out == src.read_text()
    assert main(["fmt", "--to", "nv2a-vsh", str(src)]) == 0
    assert "#pragma screenspace (line 3) has no nv2a-vsh form" in capsys.readouterr().err
