"""The lecture's lighting program as NV2A microcode for an nxdk (Xbox homebrew) project.

nxdk builds vertex shaders into a C include of 32-bit words, four per slot, that a program
pastes into an array and uploads with NV097_SET_TRANSFORM_PROGRAM; vp20compiler writes it. This
script writes the same include with vpasm (one slot per instruction, as vp20compiler, and with
--pair's co-issued MAC and ILU operations), compiles a small C program that #includes it and
prints the words back (when a C compiler is on the PATH), and decodes the include back to the
program. The program's c[k] is NV2A constant 96 + k: point NV097_SET_TRANSFORM_CONSTANT_LOAD at
96 for c[0], as nxdk code does.

Run: ``python examples/nv2a_inl.py [OUT_DIR]`` (default out/, or $VPASM_OUT_DIR); writes
OUT_DIR/lecture_lighting.inl, lecture_lighting_paired.inl and include_check.c.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import vpasm
from vpasm.asm import nv2a

ROOT = Path(__file__).resolve().parent.parent

#: A C program that includes the microcode as nxdk code does and prints it back, a slot a line.
INCLUDE_CHECK = """\
#include <stdint.h>
#include <stdio.h>

static const uint32_t program[] = {
#include "%s"
};

int main(void) {
    size_t slots = sizeof program / sizeof program[0] / 4;
    printf("%%zu\\n", slots);
    for (size_t i = 0; i < slots; i++) {
        const uint32_t *w = &program[4 * i];
        printf("%%08x %%08x %%08x %%08x\\n", (unsigned) w[0], (unsigned) w[1], (unsigned) w[2],
               (unsigned) w[3]);
    }
    return 0;
}
"""


def compile_and_read(out: Path, inl: Path) -> list[tuple[int, ...]] | None:
    """The words a C program compiled against ``inl`` sees, or None without a C compiler."""
    cc = next((c for c in (os.environ.get("CC"), "cc", "gcc", "clang") if c and shutil.which(c)),
              None)
    if cc is None:
        return None
    source = out / "include_check.c"
    source.write_text(INCLUDE_CHECK % inl.name)
    binary = out / "include_check"
    subprocess.run([cc, "-std=c99", "-Wall", "-Werror", "-o", str(binary), str(source)],
                   check=True, cwd=out)
    lines = subprocess.run([str(binary)], check=True, capture_output=True,
                           text=True).stdout.split("\n")
    return [tuple(int(w, 16) for w in line.split()) for line in lines[1:1 + int(lines[0])]]


def main() -> None:
    out = Path(sys.argv[1] if len(sys.argv) > 1 else os.environ.get("VPASM_OUT_DIR", "out"))
    out.mkdir(parents=True, exist_ok=True)
    path = ROOT / "programs" / "lecture_lighting.vp"
    program = vpasm.parse(path.read_text(), path.name)

    plain = nv2a.encode(program)
    paired = nv2a.encode(program, pair=True)
    for name, mc in (("lecture_lighting.inl", plain), ("lecture_lighting_paired.inl", paired)):
        (out / name).write_bytes(nv2a.write(mc))
    print(f"{path.name}: {len(program.instructions)} instructions, {len(plain.words)} slots; "
          f"with --pair {len(paired.words)} slots")
    print("first slot:", ", ".join(f"0x{w:08x}" for w in plain.words[0]))

    seen = compile_and_read(out, out / "lecture_lighting.inl")
    if seen is None:
        print("no C compiler on the PATH: the include was not compiled")
    else:
        assert seen == [tuple(w) for w in plain.words]
        print(f"a C program including it read {len(seen)} slots: the same words")

    back = nv2a.decode(nv2a.read((out / "lecture_lighting.inl").read_bytes()))
    assert back == program
    print("decoded back: the same program")
    again = nv2a.decode(nv2a.read((out / "lecture_lighting_paired.inl").read_bytes()))
    print(f"the paired include decodes to {len(again.instructions)} instructions:")
    print(vpasm.format(again), end="")
    sys.exit(0)


if __name__ == "__main__":
    main()
