"""Mutation testing of the core with cosmic-ray (``make mutate``): for each module, the tests
that cover it; a seeded sample of its mutants (comparison, boolean, constant and arithmetic
swaps: the kinds of slip a test must catch), each applied to the file on disk and the tests run;
then the figure (killed of those run) and each survivor with its place and its change.

A survivor is a missing test or an equivalent mutant (one no input can tell apart): review each
one and write the test or say why. The modules change places as the core moves (the policies
are going to vpasm/sim/policies/): TARGETS is the one list to keep current.

cosmic-ray mutates the working tree and puts each file back; do not edit the sources while it
runs. Sessions are kept in out/mutate/ (``--resume`` carries on an interrupted one).
"""

from __future__ import annotations

import argparse
import json
import random
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "out" / "mutate"

#: module -> the test files that cover it (a fast subset: each mutant runs them, -x).
TARGETS: dict[str, list[str]] = {
    "vpasm/verify/tolerance.py": ["tests/test_hardening2_num_item20.py",
                                  "tests/test_semantics.py"],
    "vpasm/scene/layouts.py": ["tests/test_scene.py", "tests/test_hardening_scenes.py",
                               "tests/test_hardening2_num_item19.py"],
    "vpasm/asm/validate.py": ["tests/test_assembler.py", "tests/test_hardening_asm.py"],
    "vpasm/asm/semantics.py": ["tests/test_semantics.py", "tests/test_conformance.py"],
}
# The policies: one module each in the registry (vpasm/sim/policies/) where it exists, else
# the single numerics module they come from.
_POLICY_TESTS = ["tests/test_numerics.py", "tests/test_conformance.py",
                 "tests/test_hardening2_num_item19.py"]
_REGISTRY = sorted(p.relative_to(ROOT).as_posix()
                   for p in (ROOT / "vpasm" / "sim" / "policies").glob("*.py")
                   if p.name != "__init__.py")
TARGETS.update({m: _POLICY_TESTS for m in (_REGISTRY or ["vpasm/sim/numerics.py"])})

#: Operators left out: the arithmetic swaps other than + <-> - and * <-> /, the bit and shift
#: ones (the bit tricks are tested bit for bit elsewhere) and exception/decorator removal.
EXCLUDED = [r"core/ReplaceBinaryOperator_(?!(Add_Sub|Sub_Add|Mul_Div|Div_Mul)$).*",
            r"core/ReplaceBinaryOperator_.*(BitOr|BitAnd|BitXor|LShift|RShift).*",
            r"core/ExceptionReplacer", r"core/RemoveDecorator", r"core/VariableReplacer",
            r"core/VariableInserter", r"core/ReplaceUnaryOperator_.*_Delete"]


def _run(*cmd: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(cmd, cwd=ROOT, text=True, capture_output=True, check=False)


def _session(module: str, tests: list[str], mutants: int, seed: int, resume: bool,
             timeout: float) -> dict[str, object]:
    from cosmic_ray.work_db import WorkDB, use_db
    from cosmic_ray.work_item import WorkerOutcome, WorkResult

    OUT.mkdir(parents=True, exist_ok=True)
    name = module.replace("/", "_").removesuffix(".py")
    config, db = OUT / f"{name}.toml", OUT / f"{name}.sqlite"
    command = (f"{sys.executable} -m pytest -x -q -p no:cacheprovider "
               f"-p no:randomly {' '.join(tests)}")
    excluded = ", ".join(json.dumps(e) for e in EXCLUDED)
    config.write_text(f"""[cosmic-ray]
module-path = "{module}"
timeout = {timeout}
excluded-modules = []
test-command = "{command}"

[cosmic-ray.distributor]
name = "local"

[cosmic-ray.filters.operators-filter]
exclude-operators = [{excluded}]
""")
    if not (resume and db.exists()):
        db.unlink(missing_ok=True)
        done = _run(sys.executable, "-m", "cosmic_ray.cli", "init", str(config), str(db))
        if done.returncode:
            raise SystemExit(f"cosmic-ray init {module}: {done.stderr[-2000:]}")
        done = _run(str(Path(sys.executable).with_name("cr-filter-operators")), str(db),
                    str(config))
        if done.returncode:
            raise SystemExit(f"cr-filter-operators {module}: {done.stderr[-2000:]}")
        if mutants:  # a seeded sample of what is left; the rest are marked skipped
            with use_db(str(db), WorkDB.Mode.open) as work:
                pending = sorted(item.job_id for item in work.pending_work_items)
                keep = set(random.Random(seed).sample(pending, min(mutants, len(pending))))
                for job in pending:
                    if job not in keep:
                        work.set_result(job, WorkResult(output="not in the sample",
                                                        worker_outcome=WorkerOutcome.SKIPPED))
    done = _run(sys.executable, "-m", "cosmic_ray.cli", "exec", str(config), str(db))
    if done.returncode:
        raise SystemExit(f"cosmic-ray exec {module}: {done.stderr[-2000:]}")
    return _summary(module, db)


def _summary(module: str, db: Path) -> dict[str, object]:
    from cosmic_ray.work_db import WorkDB, use_db
    from cosmic_ray.work_item import TestOutcome, WorkerOutcome

    killed, survivors, broken = 0, [], 0
    with use_db(str(db), WorkDB.Mode.open) as work:
        items = {item.job_id: item for item in work.work_items}
        for job, result in work.results:
            if result.worker_outcome == WorkerOutcome.SKIPPED:
                continue
            if result.worker_outcome != WorkerOutcome.NORMAL:
                broken += 1  # the mutant did not run (timeout counts as killed below)
                if result.worker_outcome == WorkerOutcome.ABNORMAL:
                    killed += 1
                continue
            if result.test_outcome == TestOutcome.SURVIVED:
                m = items[job].mutations[0]
                survivors.append(f"{m.module_path}:{m.start_pos[0]}: {m.operator_name} "
                                 f"#{m.occurrence}\n{result.diff}")
            else:
                killed += 1
    ran = killed + len(survivors)
    return {"module": module, "ran": ran, "killed": killed, "survived": len(survivors),
            "not run": broken, "survivors": survivors}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--mutants", type=int, default=20, help="sample size a module (0: all)")
    parser.add_argument("--seed", type=int, default=27)
    parser.add_argument("--module", action="append", choices=sorted(TARGETS),
                        help="only these modules (repeatable); default all")
    parser.add_argument("--timeout", type=float, default=600.0, help="seconds a mutant")
    parser.add_argument("--resume", action="store_true", help="carry on the saved sessions")
    args = parser.parse_args(argv)
    total_ran = total_killed = 0
    for module in args.module or list(TARGETS):
        s = _session(module, TARGETS[module], args.mutants, args.seed, args.resume,
                     args.timeout)
        total_ran += int(s["ran"])  # type: ignore[call-overload]
        total_killed += int(s["killed"])  # type: ignore[call-overload]
        print(f"{module}: {s['killed']} of {s['ran']} mutants killed"
              + (f" ({s['not run']} did not run)" if s["not run"] else ""))
        for text in s["survivors"]:  # type: ignore[attr-defined]
            print("  SURVIVED " + text.replace("\n", "\n    "))
    if total_ran:
        print(f"all: {total_killed} of {total_ran} killed ({100 * total_killed / total_ran:.0f} %)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
