"""The README's examples stay true: its scene file loads, its commands exist."""

from __future__ import annotations

import re
from pathlib import Path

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
