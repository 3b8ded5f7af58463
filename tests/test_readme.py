"""The README's examples stay true: its scene file loads, its commands exist, and every command
of its shell blocks runs as written in a scratch folder, its output checked against what the
README's text claims for it (issue 27, "the README is tested").

How a block is run: each ``$V ...`` line (with its ``\\`` continuations) goes to bash in a scratch
folder that holds what the README's commands name -- copies of programs/ and examples/scenes/,
``prog.vp`` (the lecture program), ``pos.npy``/``nrm.npy``/``c.npy`` (a sphere and the lecture's
constants) -- with ``V`` the vpasm of the interpreter running the tests (the block's own
``V=.venv/bin/vpasm`` line names the checkout's venv, which this is in CI). An optional part
``[--opt A|B]`` is left out in one run and given in others, each alternative once; a
metavariable (``--json F``) gets a file name (`PLACEHOLDERS`). The ``make``
lines are what CI itself runs; ``serve`` is started on ``--port 0`` (any free port: the README
says so) and asked for its page, since a server does not exit by itself.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest

import vpasm
from vpasm.cli.main import build_parser
from vpasm.scene.files import loads_scene

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text()


def test_readme_scene_loads() -> None:
    toml = re.search(r"```toml\n(.*?)```", README, re.S)
    assert toml is not None
    scene = loads_scene(toml.group(1), "readme.toml", ROOT / "examples" / "scenes")
    assert scene.layout.name == "lecture" and scene.objects[0].mesh.vertex_count == 12288


def test_readme_commands_exist() -> None:
    sub = next(a for a in build_parser()._actions if getattr(a, "choices", None))
    used = set(re.findall(r"^\$V (\w[\w-]*)", README, re.M))
    assert used and used <= set(sub.choices), used - set(sub.choices)
    assert README.index("make run") < README.index("## What it does")


# -- the shell blocks, run -------------------------------------------------------------------

def shell_blocks(text: str) -> list[tuple[list[str], list[str]]]:
    """The README's ```sh blocks that use ``$V``: (their set-up lines -- the plain commands
    before the first ``$V`` one, but the ``V=`` line --, their ``$V`` commands), continuation
    lines joined."""
    blocks = []
    for block in re.findall(r"```sh\n(.*?)```", text, re.S):
        lines = [ln.strip() for ln in re.sub(r"\\\n\s*", " ", block).splitlines()]
        commands = [ln for ln in lines if ln.startswith("$V ")]
        if not commands:
            continue
        setup = [ln for ln in lines[:lines.index(commands[0])]
                 if ln and not ln.startswith(("#", "V="))]
        blocks.append((setup, commands))
    return blocks


def shell_commands(text: str) -> list[str]:
    """Every ``$V`` command of the README's shell blocks."""
    return [c for _, commands in shell_blocks(text) for c in commands]


def _groups(command: str) -> list[tuple[int, int]]:
    """(start, end) of each optional ``[--...]`` part (brackets inside it, as in
    ``'o[COL0].x'``, are its own)."""
    spans, depth, start = [], 0, -1
    for i, ch in enumerate(command):
        if ch == "[" and depth == 0 and command.startswith("[--", i):
            depth, start = 1, i
        elif ch == "[" and depth:
            depth += 1
        elif ch == "]" and depth:
            depth -= 1
            if depth == 0:
                spans.append((start, i + 1))
    return spans


def variants(command: str) -> list[str]:
    """The command without its optional parts, then with all of them, the k-th alternative of
    each ``A|B|C`` choice in the k-th (as many runs as the longest choice has alternatives)."""
    spans = _groups(command)
    if not spans:
        return [command]
    parts = [command[a + 1:b - 1] for a, b in spans]
    choices = []
    for part in parts:
        m = re.fullmatch(r"(\S+) (\w+(?:\|\w+)+)", part)
        choices.append([f"{m[1]} {alt}" for alt in m[2].split("|")] if m else [part])
    out = []
    for k in range(-1, max(len(c) for c in choices)):
        text, last = "", 0
        for (a, b), alts in zip(spans, choices, strict=True):
            text += command[last:a] + ("" if k < 0 else alts[k % len(alts)])
            last = b
        out.append(re.sub(r" {2,}(?=\S)(?!#)", " ", text + command[last:]))
    return out


def subcommand(command: str) -> str:
    return command.split()[1]


#: The README's metavariables, as a user would fill them in.
PLACEHOLDERS = {"--json F": "--json out/tradeoff.json",
                "--markdown F": "--markdown out/tradeoff.md"}


def _filled(command: str) -> str:
    for name, value in PLACEHOLDERS.items():
        command = command.replace(name, value)
    return command


COMMANDS = list(dict.fromkeys(
    _filled(v) for c in shell_commands(README)
    for v in (variants(c) if not c.startswith("$V serve") else [c.split("[")[0]])))
#: The set-up lines of the block a command comes from, by command.
SETUP = {_filled(v): setup for setup, commands in shell_blocks(README) for c in commands
         for v in variants(c)}
SETUP.update({c: next(s for s, cs in shell_blocks(README) if any(
    x.startswith("$V serve") for x in cs)) for c in COMMANDS if c.startswith("$V serve")})


def test_readme_blocks_are_found() -> None:
    """The parsing above sees the README's command list (so the runs below mean something)."""
    names = {subcommand(c) for c in COMMANDS}
    assert {"check", "run", "trace", "crosscheck", "render", "encode", "decode"} <= names
    assert any("--slice 'o[COL0].x'" in c for c in COMMANDS)  # an optional part, given
    assert not any("[--" in c for c in COMMANDS)
    assert all(c in SETUP for c in COMMANDS)


def _vpasm() -> str:
    script = Path(sys.executable).with_name("vpasm")
    return str(script) if script.exists() else f"{sys.executable} -m vpasm.cli"


@pytest.fixture(scope="module")
def fixtures(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from vpasm.scene.layouts import LectureLighting
    from vpasm.scene.meshes import tetra_sphere

    d = tmp_path_factory.mktemp("readme")
    shutil.copytree(ROOT / "programs", d / "programs")
    shutil.copytree(ROOT / "examples" / "scenes", d / "examples" / "scenes")
    shutil.copy(ROOT / "programs" / "lecture_lighting.vp", d / "prog.vp")
    sphere = tetra_sphere(3)  # 768 vertices
    np.save(d / "pos.npy", sphere.positions.astype(np.float32))
    np.save(d / "nrm.npy", sphere.normals.astype(np.float32))
    np.save(d / "c.npy", LectureLighting().constants().astype(np.float32))
    return d


@pytest.fixture
def scratch(fixtures: Path, tmp_path: Path) -> Path:
    """A fresh copy of the fixtures for each command (the README's lines are alternatives: an
    earlier one's outputs must not be in a later one's way); where a command reads what
    another writes (decode reads encode's lecture.inl), that one runs first, as the README
    orders them."""
    d = tmp_path / "scratch"
    shutil.copytree(fixtures, d)
    return d


def _setup(command: str, d: Path) -> None:
    for line in SETUP[command]:
        done = run_as_written(line, d)
        assert done.returncode == 0, (line, done.stderr[-2000:])


#: Commands whose input another README command writes: the one that makes it.
NEEDS = {"decode": next((c for c in COMMANDS if subcommand(c) == "encode"), "")}


def run_as_written(command: str, cwd: Path, timeout: float = 600) -> subprocess.CompletedProcess:
    env = {**os.environ, "V": _vpasm(), "COLUMNS": "200"}
    return subprocess.run(["bash", "-c", command], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=timeout)


def _png_size(path: Path) -> tuple[int, int]:
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n", path
    return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")


def _same_results(a: str, b: str) -> None:
    """Two programs give the same bits under spec on the same random inputs."""
    pa, pb = vpasm.parse(a), vpasm.parse(b)
    rng = np.random.default_rng(3)
    attrs = {k: rng.normal(size=(64, 4)).astype(np.float32) for k in (0, 2)}
    consts = rng.normal(size=(96, 4)).astype(np.float32)
    ra, rb = vpasm.run(pa, attrs, consts), vpasm.run(pb, attrs, consts)
    assert ra.keys() == rb.keys()
    for k in ra:
        assert np.array_equal(ra[k].view(np.uint32), rb[k].view(np.uint32)), k


def check_claims(command: str, out: str, d: Path) -> None:
    """What the README says of each command, checked on its output and files."""
    sub, words = subcommand(command), command.split()
    lecture = (d / "programs" / "lecture_lighting.vp").read_text()
    if sub == "list":  # the built-in programs and scenes, usable by name
        assert "lecture_lighting" in out and "lecture" in out.replace("lecture_lighting", "")
    elif sub == "check":  # every file named passes every rule (warnings aside)
        count = sum(len(list(d.glob(w))) for w in words[2:] if not w.startswith("-")
                    and "*" in w) if any("*" in w for w in words) else 1
        assert out.count(": ok") == count, out
    elif sub == "fmt" and ("--check" in words or "-i" in words):  # already canonical
        assert out == ""
    elif sub == "fmt":  # canonical text: formatting it again changes nothing
        (d / "fmt_once.vp").write_text(out)
        again = run_as_written("$V fmt fmt_once.vp", d)
        assert again.returncode == 0 and again.stdout == out
        _same_results(out, lecture)
    elif sub == "info" and "--slice" in command:  # the instructions o[COL0].x depends on
        assert "LIT R2, R1;" in out and "MAD o[COL0].xyz" in out
    elif sub == "info":
        assert "dead components" in out and "reads before write" in out
    elif sub == "run" and words[2] == "lecture":  # a scene: its program over its mesh
        assert "lecture (scene: lecture_lighting.vp): 12288 vertices" in out
        assert "HPOS" in out and "COL0" in out
    elif sub == "run" and "state_normalize" in command:  # the c[] a state program writes
        # (3, 0, 4) normalized: 0.6 and 0.8 as the spec's rounding toward zero gives them
        assert "c[32]" in out and "0.599999964 0 0.800000012 1" in out, out
    elif sub == "run" and "out.npz" in command:
        with np.load(d / "out.npz") as z:
            assert z["HPOS"].shape == z["COL0"].shape == (768, 4)
        assert "HPOS: 0 of 768 vertices non-finite" in out  # --check-finite
    elif sub == "run":  # past memory: NAME.npy files
        folder = d / "out" / "run"
        assert sorted(p.name for p in folder.iterdir()) == ["COL0.npy", "HPOS.npy"]
        assert np.load(folder / "COL0.npy", mmap_mode="r").shape == (768, 4)
    elif sub == "trace" and "dialects" in command:  # a dialect's program, traced
        assert "(numerics spec; * = feeds the outputs it writes)" in out and "*" in out
    elif sub == "trace":  # one vertex, instruction by instruction; * marks what feeds it
        assert "LIT R2, R1;" in out and "*" in out
    elif sub == "crosscheck":
        assert "within tolerance" in out
    elif sub == "tradeoff":
        assert _png_size(d / "out" / "tradeoff.png")[0] > 100
        if "--json" in command:
            report = json.loads((d / "out" / "tradeoff.json").read_text())
            assert report
        if "--markdown" in command:
            assert "|" in (d / "out" / "tradeoff.md").read_text()
    elif sub == "render":
        size = re.search(r"--size (\d+)x(\d+)", command)
        w, h = (int(size[1]), int(size[2])) if size else (512, 512)
        assert _png_size(d / "out" / "lecture.png") == ((3 * w, h) if "--compare" in words
                                                        else (w, h))
    elif sub == "validate-lighting" and "--grid" in command:  # first axis slowest
        rows = re.findall(r"n_s=(\d+) light=([\d,]+)", out)
        assert rows == [(n, light) for n in ("1", "5", "32") for light in ("1,1,1", "0,0,1")]
    elif sub == "validate-lighting" and command.split()[2] == "examples/scenes":
        count = len(list((d / "examples" / "scenes").glob("*.toml")))
        assert f"{count} passed, 0 beyond tolerance, 0 could not be validated, of {count}" in out
    elif sub == "validate-lighting" and "spotlight" in command:  # GL itself, or the equation
        assert "PASS" in out and "FAIL" not in out, out
    elif sub == "validate-lighting":  # "It passes the lecture program (max error 4.2e-7)"
        claimed = re.search(r"passes the lecture program \(max error ([\d.e-]+)\)", README)
        assert claimed and "PASS" in out
        measured = float(re.search(r"max error ([\d.e+-]+),", out)[1])
        assert f"{measured:.1e}" == f"{float(claimed[1]):.1e}"
        if "--error-image" in command:
            assert _png_size(d / "out" / "err.png")[0] > 0
    elif sub == "layouts":
        assert all(f"{name}:" in out for name in ("lecture", "gl_light", "mvp", "none"))
    elif sub == "encode" and words[2].endswith(".vsh"):  # nv2a-vsh's own words, pairs kept
        assert " + " in out and "slots of 4 words" in out
    elif sub == "encode":  # "the lecture program takes 12 slots instead of 13"
        slots = "12 slots" if "--pair" in words else "13 slots"
        assert slots in out and (d / "lecture.inl").stat().st_size > 0
    elif sub == "decode":  # decoding an encoded program gives it back
        _same_results(out, lecture)
    else:
        raise AssertionError(f"the README has a command this test does not check: {command}")


@pytest.mark.gl
@pytest.mark.parametrize("command", COMMANDS)
def test_readme_command_runs_as_written(command: str, scratch: Path) -> None:
    _setup(command, scratch)
    if subcommand(command) == "serve":
        _serve(command, scratch)
        return
    if subcommand(command) in NEEDS:
        first = run_as_written(NEEDS[subcommand(command)], scratch)
        assert first.returncode == 0, first.stderr[-3000:]
    result = run_as_written(command, scratch)
    assert result.returncode == 0, (result.stdout[-3000:], result.stderr[-3000:])
    assert "Traceback" not in result.stderr
    check_claims(command, result.stdout, scratch)


def _serve(command: str, d: Path) -> None:
    """``vpasm serve`` on any free port: it says where it listens and serves its page there."""
    cmd = re.sub(r"--port \d+|--open", "", command).strip() + " --port 0"
    # A class server's --host is this machine's address: here the loopback one stands in for
    # it (the --allow-host and --token parts run as written), so nothing listens outside.
    cmd = re.sub(r"--host \S+", "--host 127.0.0.1", cmd)
    env = {**os.environ, "V": _vpasm()}
    proc = subprocess.Popen(["bash", "-c", "exec " + cmd], cwd=d, env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    try:
        deadline, url, seen = time.monotonic() + 120, None, []
        while url is None and time.monotonic() < deadline:
            line = proc.stdout.readline()  # type: ignore[union-attr]
            if not line:
                break
            seen.append(line)
            m = re.search(r"http://127\.0\.0\.1:\d+/?(\?token=[^\s]+)?", line)
            url = m[0] if m else None
        assert url, "".join(seen)
        with urllib.request.urlopen(url, timeout=30) as page:
            assert page.status == 200 and b"<html" in page.read().lower()
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
