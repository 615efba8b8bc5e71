"""Mutation check of the physics: apply each mutant of scripts/mutants.txt to a scratch copy
of the tree, build it incrementally, run the tests that must catch it, revert, and print the
table "mutant -> caught by". Run through scripts/mutation.sh (docs/testing.md).

The repository's own sources are never edited: the tracked files are copied (only those whose
content changed since the last run, so that the scratch build stays incremental) into a scratch
directory with its own CMake build, and every mutant is applied and reverted there.
"""

from __future__ import annotations

import argparse
import dataclasses
import fnmatch
import os
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import List, Optional, Sequence

ROOT = Path(__file__).resolve().parent.parent


@dataclasses.dataclass(frozen=True)
class Mutant:
    name: str
    quick: bool
    file: str
    search: str
    replacement: str
    ctest: bool
    pytest: tuple[str, ...]
    line: int


@dataclasses.dataclass(frozen=True)
class Outcome:
    mutant: Mutant
    caught: bool
    caught_by: str
    seconds: float


def parse_mutants(path: Path) -> List[Mutant]:
    mutants: List[Mutant] = []
    errors: List[str] = []
    for number, raw in enumerate(path.read_text().splitlines(), start=1):
        if not raw.strip() or raw.lstrip().startswith("#"):
            continue
        parts = raw.split(" | ")
        if len(parts) != 5:
            errors.append(
                f"{path.name}:{number}: expected 5 fields 'ID | FILE | SEARCH | REPLACEMENT | "
                f"CHECK' separated by ' | ', got {len(parts)}"
            )
            continue
        name, file, search, replacement, check = (p.strip() for p in parts)
        quick = name.startswith("*")
        name = name.lstrip("*")
        ctest = False
        pytest_files: tuple[str, ...] = ()
        kinds, _, files = check.partition(":")
        for kind in kinds.split("+"):
            if kind == "ctest":
                ctest = True
            elif kind == "pytest":
                pytest_files = tuple(files.split())
                if not pytest_files:
                    errors.append(f"{path.name}:{number}: {name}: 'pytest:' needs test files")
            else:
                errors.append(f"{path.name}:{number}: {name}: unknown check {kind!r}")
        mutants.append(
            Mutant(
                name,
                quick,
                file,
                search.replace("\\n", "\n"),
                replacement.replace("\\n", "\n"),
                ctest,
                pytest_files,
                number,
            )
        )
    names = [m.name for m in mutants]
    for n in sorted({n for n in names if names.count(n) > 1}):
        errors.append(f"{path.name}: mutant name {n!r} is used twice")
    if errors:
        raise SystemExit("mutation: bad mutant list:\n  " + "\n  ".join(errors))
    return mutants


def check_search_strings(mutants: Sequence[Mutant], tree: Path) -> None:
    """Every search string must occur exactly once in its file (of the tree as it is now)."""
    errors = []
    for m in mutants:
        target = tree / m.file
        if not target.is_file():
            errors.append(f"{m.name} (mutants.txt:{m.line}): file {m.file} does not exist")
            continue
        count = target.read_text().count(m.search)
        if count != 1:
            where = "does not occur" if count == 0 else f"occurs {count} times"
            errors.append(
                f"{m.name} (mutants.txt:{m.line}): the search string {m.search!r} {where} in "
                f"{m.file} (expected exactly once: update the mutant to the current code)"
            )
    if errors:
        print(
            "mutation: ERROR, search strings that no longer match (nothing was run):\n  "
            + "\n  ".join(errors),
            file=sys.stderr,
        )
        raise SystemExit(2)


def run(cmd: Sequence[str], cwd: Path, env: dict[str, str], log: Path) -> int:
    with log.open("a") as out:
        out.write(f"\n$ {' '.join(cmd)}\n")
        out.flush()
        return subprocess.run(
            list(cmd), cwd=cwd, env=env, stdout=out, stderr=subprocess.STDOUT
        ).returncode


def sync_tree(scratch: Path) -> None:
    """Copies the tracked files (as they are in the working tree) into scratch/src, touching
    only the files whose content differs, and removes tracked-before files that are gone."""
    files = (
        subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, check=True, capture_output=True)
        .stdout.decode()
        .split("\0")
    )
    src = scratch / "src"
    wanted = set()
    for rel in files:
        if not rel or not (ROOT / rel).is_file():
            continue
        wanted.add(rel)
        source, target = ROOT / rel, src / rel
        data = source.read_bytes()
        if target.is_file() and target.read_bytes() == data:
            continue
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(data)
        shutil.copymode(source, target)
    # os.walk does not follow symbolic links: src/.venv (a link to the repository's .venv) is
    # never entered, let alone cleaned.
    for top, dirs, names in os.walk(src):
        if Path(top) == src:
            dirs[:] = [d for d in dirs if d not in ("build", ".venv", ".pytest_cache")]
        dirs[:] = [d for d in dirs if d != "__pycache__"]
        for name in names:
            path = Path(top) / name
            rel = path.relative_to(src).as_posix()
            if rel not in wanted and not path.is_symlink() and not rel.endswith(".so"):
                path.unlink()


def failed_ctests(log_text: str) -> List[str]:
    m = re.search(r"The following tests FAILED:\n((?:\s+\d+ - .*\n?)+)", log_text)
    if not m:
        return []
    names = [re.sub(r"^\s*\d+ - ", "", ln).strip() for ln in m.group(1).splitlines()]
    # "(Timeout)" stays in the name: the table shows which tests were caught by the timeout.
    return [re.sub(r" \((Failed|SEGFAULT|Subprocess aborted|Exception)\)$", "", n)
            for n in names if n]  # fmt: skip


def slowest_ctest(log_text: str) -> float:
    """The longest time [s] of a test in a ctest log ("... Passed    1.52 sec")."""
    times = re.findall(r"\s(?:Passed|\*\*\*Skipped)\s+([0-9.]+) sec", log_text)
    return max((float(t) for t in times), default=0.0)


def failed_pytests(log_text: str) -> List[str]:
    return re.findall(r"^FAILED (\S+)", log_text, flags=re.M) + re.findall(
        r"^ERROR (\S+)", log_text, flags=re.M
    )


# cpp/CMakeLists.txt's layers, each after the layers it depends on, and the layers that use
# each one (transitively): a mutant of layer L can only change the tests of L and of its users.
LAYERS = (
    "base",
    "model",
    "solvers",
    "trajectory",
    "control",
    "simulation",
    "analysis",
    "realtime",
)
# The simulation tests link the analysis layer as a fixture (tests/cpp/CMakeLists.txt), so
# they are among analysis's users.
LAYER_USERS = {
    "base": LAYERS,
    "model": ("model", "trajectory", "control", "simulation", "analysis", "realtime"),
    "solvers": ("solvers", "control", "simulation", "realtime"),
    "trajectory": ("trajectory", "simulation", "analysis", "realtime"),
    "control": ("control", "simulation", "realtime"),
    "simulation": ("simulation", "realtime"),
    "analysis": ("analysis", "simulation"),
    "realtime": ("realtime",),
}


def layer_of(file: str) -> Optional[str]:
    """The layer of a C++ source or header (cpp/src/<layer>/, cpp/include/cablerobot/<layer>/)."""
    parts = Path(file).parts
    for prefix in (("cpp", "src"), ("cpp", "include", "cablerobot")):
        n = len(prefix)
        if tuple(parts[:n]) == prefix and len(parts) > n + 1 and parts[n] in LAYER_USERS:
            return parts[n]
    return None


def failed_gtests(output: str) -> List[str]:
    """The failed test names of a GoogleTest executable's output, in order, once each."""
    names = re.findall(r"^\[  FAILED  \] ([^\s,]+)", output, flags=re.M)
    return list(dict.fromkeys(n for n in names if not n[0].isdigit()))


# The search's own tests (a scripted simulator) and the fast-path physics; test_dlcc_physics
# (minutes per run of the suite) is left out to keep mutmut's time at minutes.
MUTMUT_TESTS = (
    "tests/python/test_dlcc_search.py",
    "tests/python/test_envelope.py",
)


# The search and the constraint checks (the functions whose mistakes change a DLCC): mutmut's
# mutant-name patterns. "all" mutates every function of dlcc.py (about 1400 mutants, hours here).
MUTMUT_FUNCTIONS = (
    "cablerobot.dlcc.x_find_dlcc__mutmut_*",
    "cablerobot.dlcc.x__check_matrix_lower__mutmut_*",
    "cablerobot.dlcc.x__first_violation__mutmut_*",
)


def run_mutmut(scratch: Path, jobs: int, scope: str) -> int:
    """mutmut on python/cablerobot/dlcc.py in scratch/ (a copy laid out as mutmut expects:
    the package under src/, with the installed extension module beside it)."""
    venv_python = ROOT / ".venv" / "bin" / "python"
    python = str(venv_python) if venv_python.exists() else sys.executable
    env = dict(os.environ)
    env.update(OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MPLBACKEND="Agg")
    env.pop("PYTHONPATH", None)
    probe = subprocess.run(
        [python, "-c", "import mutmut, cablerobot._core as c; print(c.__file__)"],
        capture_output=True, text=True, env=env, cwd="/",
    )  # fmt: skip
    if probe.returncode != 0:
        raise SystemExit(
            "mutation: --mutmut needs mutmut and the installed package in .venv "
            "(bash scripts/setup.sh; .venv/bin/pip install mutmut==3.8.1):\n" + probe.stderr
        )
    core = Path(probe.stdout.strip())
    if scratch.exists():
        shutil.rmtree(scratch)
    (scratch / "src").mkdir(parents=True)
    shutil.copytree(ROOT / "python" / "cablerobot", scratch / "src" / "cablerobot",
                    ignore=shutil.ignore_patterns("__pycache__", "_core*.so"))  # fmt: skip
    shutil.copy2(core, scratch / "src" / "cablerobot" / core.name)
    shutil.copytree(ROOT / "tests" / "python", scratch / "tests" / "python",
                    ignore=shutil.ignore_patterns("__pycache__"))  # fmt: skip
    tests = " ".join(f'"{t}",' for t in MUTMUT_TESTS)
    (scratch / "pyproject.toml").write_text(
        "[tool.pytest.ini_options]\n"
        'addopts = ["-p", "no:cacheprovider"]\n'
        'markers = ["slow: long closed-loop runs"]\n'
        "[tool.mutmut]\n"
        'source_paths = ["src/cablerobot"]\n'
        'only_mutate = ["src/cablerobot/dlcc.py"]\n'
        f"pytest_add_cli_args_test_selection = [{tests}]\n"
    )
    started = time.monotonic()
    names = [] if scope == "all" else list(MUTMUT_FUNCTIONS)
    code = subprocess.run(
        [python, "-m", "mutmut", "run", "--max-children", str(jobs), *names], cwd=scratch, env=env
    ).returncode
    results = subprocess.run(
        [python, "-m", "mutmut", "results", "--all", "true"],
        cwd=scratch, env=env, capture_output=True, text=True,
    )  # fmt: skip
    (scratch / "results.txt").write_text(results.stdout)
    counts: dict[str, int] = {}
    for line in results.stdout.splitlines():
        name, _, status = line.strip().rpartition(": ")
        if name and (scope == "all" or any(fnmatch.fnmatch(name, p) for p in MUTMUT_FUNCTIONS)):
            counts[status] = counts.get(status, 0) + 1
    total = sum(counts.values())
    killed = counts.get("killed", 0)
    print(f"\nmutmut on python/cablerobot/dlcc.py: {counts} ({total} mutants)")
    if total:
        print(f"mutmut score (killed / all): {killed}/{total} = {100 * killed / total:.0f} %")
    print(f"mutmut: {(time.monotonic() - started) / 60:.1f} min; list in {scratch}/results.txt")
    return code


def run_order(mutants: Sequence[Mutant]) -> List[Mutant]:
    """Cheapest first (Python, then C++ sources, then headers that many files include), so that
    an interrupted run has covered the most mutants; the mutants of one file together."""
    first_line: dict[str, int] = {}
    for m in mutants:
        first_line.setdefault(m.file, m.line)
    return sorted(
        mutants,
        key=lambda m: (m.file.endswith(".hpp"), not m.file.endswith(".py"), first_line[m.file]),
    )


def run_workers(mutants: Sequence[Mutant], args: argparse.Namespace, scratch: Path) -> int:
    """--workers N: the mutants, in run order, dealt in turn to N runs of this script side by
    side, each with its own scratch tree (SCRATCH/w1, ...) and one build job: a mutant's
    compile is one process on one core, so two workers keep both cores of a 2-core machine
    busy where one worker leaves one idle during every compile and every test executable."""
    order = run_order(mutants)
    n = min(args.workers, len(order))
    groups = [order[k::n] for k in range(n)]
    started = time.monotonic()
    procs = []
    for k, group in enumerate(groups, start=1):
        cmd = [sys.executable, str(Path(__file__).resolve()), "--workers", "1", "--jobs", "1",
               "--scratch", str(scratch / f"w{k}"), "--only", ",".join(m.name for m in group)]  # fmt: skip
        if args.every_test:
            cmd.append("--every-test")
        procs.append(subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                      text=True, errors="replace",
                                      env=dict(os.environ, PYTHONUNBUFFERED="1")))  # fmt: skip
    print(f"mutation: {len(order)} mutants in {n} workers ({scratch}/w1 ... w{n})", flush=True)

    def relay(k: int, proc: subprocess.Popen[str]) -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            print(f"[w{k}] {line}", end="", flush=True)

    threads = [threading.Thread(target=relay, args=(k, p)) for k, p in enumerate(procs, 1)]
    for t in threads:
        t.start()
    try:
        codes = [p.wait() for p in procs]
    except KeyboardInterrupt:
        # The workers got the same SIGINT: each restores its scratch tree and stops.
        for p in procs:
            p.wait()
        print("\nmutation: interrupted")
        return 130
    for t in threads:
        t.join()
    rows: dict[str, str] = {}
    for k in range(1, n + 1):
        table = scratch / f"w{k}" / "table.md"
        for line in table.read_text().splitlines()[2:] if table.is_file() else []:
            rows[line.split(" | ")[0].lstrip("| ").strip()] = line
    merged = "| mutant | file | caught by | s |\n|---|---|---|---|\n" + "".join(
        rows[m.name] + "\n" for m in mutants if m.name in rows
    )
    (scratch / "table.md").write_text(merged)
    survivors = [m.name for m in mutants if m.name in rows and "NOT CAUGHT" in rows[m.name]]
    print("\n" + merged)
    print(
        f"mutation: {len(rows) - len(survivors)} of {len(rows)} mutants caught (of "
        f"{len(mutants)} listed) in {(time.monotonic() - started) / 60:.1f} min, {n} workers"
    )
    if survivors:
        print("mutation: SURVIVED: " + ", ".join(survivors))
    other = [c for c in codes if c not in (0, 1)]
    if other:
        print(f"mutation: a worker stopped with exit status {other[0]} (see its lines above)")
        return other[0]
    return 1 if survivors or len(rows) < len(mutants) else 0


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = argparse.ArgumentParser(prog="scripts/mutation.sh", description=__doc__)
    parser.add_argument("--quick", action="store_true", help="only the mutants marked '*'")
    parser.add_argument("--only", default="", help="comma-separated mutant names")
    parser.add_argument("--list", action="store_true", help="list the mutants and exit")
    parser.add_argument("--check", action="store_true", help="only check the search strings")
    parser.add_argument(
        "--scratch",
        default=os.environ.get("MUTATION_DIR", str(ROOT / "build" / "mutation")),
        help="scratch directory (default build/mutation; kept between runs for speed)",
    )
    parser.add_argument("--jobs", type=int, default=2, help="build jobs (of one worker)")
    parser.add_argument(
        "--workers",
        type=int,
        default=2,
        help="runs side by side, each with its own scratch tree and one build job (default 2, "
        "for 2 cores; 1: one run with --jobs build jobs)",
    )
    parser.add_argument(
        "--first-failure",
        action="store_true",
        help="(the default) stop a mutant at its first failing test",
    )
    parser.add_argument(
        "--every-test",
        action="store_true",
        help="build everything and run all of ctest for every mutant (slow; the table names "
        "every failing test) instead of the tests of the mutant's layer first, stopping at the "
        "first failure",
    )
    parser.add_argument(
        "--mutmut", action="store_true", help="run mutmut on python/cablerobot/dlcc.py instead"
    )
    parser.add_argument(
        "--mutmut-scope",
        choices=("search", "all"),
        default="search",
        help="with --mutmut: the search and constraint functions (default) or all of dlcc.py",
    )
    args = parser.parse_args(argv)
    if args.mutmut:
        return run_mutmut(ROOT / "build" / "mutmut", args.jobs, args.mutmut_scope)

    mutants = parse_mutants(ROOT / "scripts" / "mutants.txt")
    if args.only:
        wanted = [w.strip() for w in args.only.split(",") if w.strip()]
        unknown = [w for w in wanted if w not in {m.name for m in mutants}]
        if unknown:
            raise SystemExit(f"mutation: --only: unknown mutant(s) {', '.join(unknown)}")
        mutants = [m for m in mutants if m.name in wanted]
    elif args.quick:
        mutants = [m for m in mutants if m.quick]
    if args.list:
        for m in mutants:
            checks = ("ctest " if m.ctest else "") + " ".join(m.pytest)
            print(f"{'*' if m.quick else ' '} {m.name:45s} {m.file:50s} {checks}")
        return 0
    check_search_strings(mutants, ROOT)
    if args.check:
        print(f"mutation: all {len(mutants)} search strings match exactly once")
        return 0

    started = time.monotonic()
    scratch = Path(args.scratch).resolve()
    if ROOT in scratch.parents and scratch.parts[len(ROOT.parts)] != "build":
        raise SystemExit("mutation: --scratch inside the repository must be under build/")
    if args.workers > 1 and len(mutants) > 1:
        return run_workers(mutants, args, scratch)
    # The scratch build sits at src/build/cpp, as build/cpp does in the repository, so that the
    # compiler cache (CCACHE_BASEDIR) sees the same relative paths and hits.
    src = scratch / "src"
    build = src / "build" / "cpp"
    scratch.mkdir(parents=True, exist_ok=True)
    log = scratch / "mutation.log"
    log.write_text("")
    print(f"mutation: scratch tree {src}, log {log}", flush=True)
    sync_tree(scratch)
    check_search_strings(mutants, src)

    env = dict(os.environ)
    env.update(OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MPLBACKEND="Agg")
    venv_python = ROOT / ".venv" / "bin" / "python"
    python = str(venv_python) if venv_python.exists() else sys.executable
    env["PATH"] = f"{Path(python).parent}{os.pathsep}{env.get('PATH', '')}"
    need_python = any(m.pytest for m in mutants)
    configure = [
        "cmake", "-S", str(src), "-B", str(build), "-G", "Ninja",
        # The options of scripts/setup.sh's build/cpp (-march=native included): with other
        # flags no object of that build is a compiler-cache hit, and the scratch tree's first
        # build is a full compile instead of mostly cache hits.
        "-DCMAKE_BUILD_TYPE=Release", "-DCABLEROBOT_BUILD_TESTS=ON",
        "-DCABLEROBOT_NATIVE_ARCH=ON", "-DCABLEROBOT_BUILD_BENCHMARKS=OFF",
        # The compilers' names of both builds of scripts/setup.sh (ccache's key includes them).
        "-DCMAKE_C_COMPILER=gcc", "-DCMAKE_CXX_COMPILER=g++",
        f"-DCABLEROBOT_BUILD_PYTHON={'ON' if need_python else 'OFF'}",
    ]  # fmt: skip
    if need_python:
        cmakedir = subprocess.run(
            [python, "-m", "pybind11", "--cmakedir"], check=True, capture_output=True, text=True
        ).stdout.strip()
        # pybind11's include directory is on every binding object's command line. Through the
        # link src/.venv -> the repository's .venv it lies inside the scratch tree, so that
        # CCACHE_BASEDIR makes it relative (../../../.venv/..., as in the extension build of
        # scripts/setup.sh, build/<wheel tag>/bindings): the binding objects are cache hits in
        # every clone instead of misses keyed by this clone's absolute path.
        venv = ROOT / ".venv"
        if Path(cmakedir).is_relative_to(venv):
            link = src / ".venv"
            if not link.is_symlink():
                link.symlink_to(venv, target_is_directory=True)
            cmakedir = str(link / Path(cmakedir).relative_to(venv))
        configure += [f"-Dpybind11_DIR={cmakedir}", f"-DPython_EXECUTABLE={python}"]
    # The compiler cache: CMakeLists.txt's own launcher (ccache with CCACHE_BASEDIR set to the
    # tree, so that the scratch copy's objects are the cache entries of build/cpp's). A plain
    # `-DCMAKE_CXX_COMPILER_LAUNCHER=ccache` here would switch that off: every object of the
    # scratch tree a miss (its paths absolute), so a cached one is removed.
    if "CMAKE_CXX_COMPILER_LAUNCHER" not in env:
        configure += ["-UCMAKE_CXX_COMPILER_LAUNCHER", "-UCMAKE_C_COMPILER_LAUNCHER"]
    if run(configure, scratch, env, log) != 0:
        raise SystemExit(f"mutation: configuring the scratch build failed (see {log})")

    def build_tree(with_core: bool) -> bool:
        """Builds what the tests need: the C++ tests and executables (the default targets but
        the extension module), and the extension module when pytest runs."""
        tests = sorted(p.stem for p in (src / "tests" / "cpp").rglob("test_*.cpp"))
        targets = tests + [
            a.stem.replace("_", "-") for a in sorted((src / "cpp" / "apps").glob("*.cpp"))
        ]
        if with_core:
            targets.append("_core")
        return build_targets(targets)

    def build_targets(targets: Sequence[str]) -> bool:
        cmd = ["cmake", "--build", str(build), "-j", str(args.jobs), "--target", *targets]
        ok = run(cmd, scratch, env, log) == 0
        if ok and "_core" in targets:
            # The Python package of the scratch tree, with the extension just built.
            for old in (src / "python" / "cablerobot").glob("_core*.so"):
                old.unlink()
            for so in (build / "bindings").glob("_core*.so"):
                shutil.copy2(so, src / "python" / "cablerobot" / so.name)
        return ok

    # The GoogleTest executables, by layer (tests/cpp/<layer>/test_<unit>.cpp), run directly
    # (not through ctest): so that a mutant builds only the executables it runs.
    gtests = {p.stem: p.parent.name for p in sorted((src / "tests" / "cpp").rglob("test_*.cpp"))}
    gtest_dir = build / "tests" / "cpp"  # their binary and working directory (ctest's)
    gtest_seconds: dict[str, float] = {}
    gtest_limit: dict[str, float] = {}
    # The executables that caught the mutants of each file so far: tried first for the next.
    catchers: dict[str, List[str]] = {}

    def run_gtest(name: str, limit: float, first_failure: bool) -> tuple[bool, List[str]]:
        cmd = [str(gtest_dir / name)] + (["--gtest_fail_fast"] if first_failure else [])
        with log.open("a") as out:
            out.write(f"\n$ {' '.join(cmd)}\n")
        proc = subprocess.Popen(
            cmd, cwd=gtest_dir, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
            text=True, errors="replace", start_new_session=True,
        )  # fmt: skip
        timed_out = False
        try:
            output, _ = proc.communicate(timeout=limit)
        except subprocess.TimeoutExpired:
            timed_out = True
            os.killpg(proc.pid, signal.SIGKILL)
            output, _ = proc.communicate()
        with log.open("a") as out:
            out.write(output)
        if proc.returncode == 0 and not timed_out:
            return True, []
        failed = failed_gtests(output)
        if not failed:
            # A timeout or a crash: the test that was running.
            running = re.findall(r"^\[ RUN      \] (\S+)", output, flags=re.M)
            what = "(Timeout)" if timed_out else f"(exit status {proc.returncode})"
            failed = [f"{running[-1] if running else name} {what}"]
        return False, failed

    def gtests_first(m: Mutant) -> tuple[bool, List[str]]:
        """The GoogleTest executables that can see the mutant (its layer's and its users'),
        each built just before it runs: those that caught this file's earlier mutants first,
        then the tests of the mutated unit, then by layer and baseline time; stops at the
        first failing test. Returns (passed, failed tests)."""
        layer = layer_of(m.file)
        users = LAYER_USERS[layer] if layer else LAYERS
        names = [n for n in gtests if gtests[n] in users]
        # The tests of the mutated unit first: a test named after the file
        # (segment_distance.cpp: test_segment_distance), or one that includes the header.
        stem, header = Path(m.file).stem, Path(m.file).name

        def own(n: str) -> bool:
            if n == f"test_{stem}":
                return True
            source = src / "tests" / "cpp" / gtests[n] / f"{n}.cpp"
            return header.endswith(".hpp") and f'/{header}"' in source.read_text()

        names.sort(key=lambda n: (not own(n), users.index(gtests[n]), gtest_seconds.get(n, 0.0)))
        for n in reversed(catchers.get(m.file, [])):
            if n in names:
                names.remove(n)
                names.insert(0, n)
        for n in names:
            if not build_targets([n]):
                raise SystemExit(
                    f"mutation: building {n} with mutant {m.name} failed or was interrupted "
                    f"(a replacement that does not compile, or a killed compiler; see {log})"
                )
            ok, failed = run_gtest(n, gtest_limit.get(n, 600.0), first_failure=True)
            if not ok:
                found = catchers.setdefault(m.file, [])
                if n in found:
                    found.remove(n)
                found.insert(0, n)
                return False, [f"{f} [{n}]" for f in failed]
        return True, []

    py_env = dict(env)
    py_env["PYTHONPATH"] = str(src / "python")

    # Per-test timeout [s]: 600 for the baseline, then ten times its slowest test (at least
    # 60 s). A mutant that makes the dynamics unstable can leave a run's integrator crawling
    # for minutes (measured: nt_damping_sign kept one 7 s run busy for more than 3 minutes);
    # such a test times out, and a timeout counts as a failure (it is one: the mutant changed
    # what the test computes).
    timeout = [600.0]

    def ctest(first_failure: bool = False) -> tuple[bool, List[str]]:
        before = log.read_text()
        stop = ["--stop-on-failure"] if first_failure else []
        code = run(
            ["ctest", "--test-dir", str(build), "-j", str(args.jobs), "--output-on-failure",
             "--timeout", f"{timeout[0]:.0f}", *stop],
            scratch, env, log,
        )  # fmt: skip
        return code == 0, failed_ctests(log.read_text()[len(before) :])

    def pytest(files: Sequence[str]) -> tuple[bool, List[str]]:
        before = log.read_text()
        code = run(
            [python, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", *files],
            src, py_env, log,
        )  # fmt: skip
        return code == 0, failed_pytests(log.read_text()[len(before) :])

    print("mutation: building the unmutated scratch tree and running the baseline", flush=True)
    # A list without C++ checks (the Python mutants) needs the extension module only.
    if not (build_tree(need_python) if any(m.ctest for m in mutants) else build_targets(["_core"])):
        raise SystemExit(f"mutation: the unmutated tree does not build (see {log})")
    if any(m.ctest for m in mutants):
        before = log.read_text()
        ok, failed = ctest()
        if not ok:
            raise SystemExit(f"mutation: the unmutated tree fails ctest: {failed} (see {log})")
        timeout[0] = max(60.0, 10.0 * slowest_ctest(log.read_text()[len(before) :]))
        print(f"mutation: ctest timeout per test {timeout[0]:.0f} s", flush=True)
        if not args.every_test:
            # Each executable on its own, timed: its limit is ten times that (at least 60 s).
            for n in gtests:
                t0 = time.monotonic()
                ok, failed = run_gtest(n, 600.0, first_failure=False)
                if not ok:
                    raise SystemExit(f"mutation: the unmutated {n} fails: {failed} (see {log})")
                gtest_seconds[n] = time.monotonic() - t0
                gtest_limit[n] = max(60.0, 10.0 * gtest_seconds[n])
    baseline_py = sorted({f for m in mutants for f in m.pytest})
    if baseline_py:
        ok, failed = pytest(baseline_py)
        if not ok:
            raise SystemExit(f"mutation: the unmutated tree fails pytest: {failed} (see {log})")

    mutants = run_order(mutants)
    table = scratch / "table.md"
    table.write_text("| mutant | file | caught by | s |\n|---|---|---|---|\n")
    outcomes: List[Outcome] = []

    def build_or_stop(m: Mutant, with_core: bool, targets: Sequence[str] = ()) -> None:
        """A build that fails stops the run: a killed build (signal) is not a compile error of
        the mutant, and nothing after it would be measured on a known tree."""
        if not (build_targets(targets) if targets else build_tree(with_core)):
            raise SystemExit(
                f"mutation: building mutant {m.name} failed or was interrupted (a replacement "
                f"that does not compile, or a killed compiler; see {log})"
            )

    try:
        for i, m in enumerate(mutants, start=1):
            t0 = time.monotonic()
            target = src / m.file
            original = target.read_text()
            target.write_text(original.replace(m.search, m.replacement, 1))
            print(f"[{i}/{len(mutants)}] {m.name} ...", end=" ", flush=True)
            caught_by: List[str] = []
            missed: List[str] = []
            try:
                # Builds only what runs next: the GoogleTest executables one at a time (the
                # first that fails ends the C++ check), everything before a whole ctest, the
                # extension module before pytest (for a Python mutant this only brings it back
                # to the unmutated sources if an earlier mutant left it built from its own).
                if m.ctest:
                    ok, failed = (True, []) if args.every_test else gtests_first(m)
                    if ok:
                        # No test of its layer caught it: everything, the whole of ctest.
                        build_or_stop(m, False)
                        ok, failed = ctest(not args.every_test)
                    if ok:
                        missed.append("ctest")
                    else:
                        caught_by.append(
                            f"ctest ({len(failed)}: " + ", ".join(failed[:3])
                            + (", ..." if len(failed) > 3 else "") + ")"
                        )  # fmt: skip
                if m.pytest:
                    build_or_stop(m, True, ["_core"])
                    ok, failed = pytest(m.pytest)
                    if ok:
                        missed.append("pytest")
                    else:
                        caught_by.append("pytest (" + ", ".join(failed[:2]) + ")")
            finally:
                target.write_text(original)
            caught = not missed
            text = "; ".join(caught_by) if caught else "NOT CAUGHT by " + " and ".join(missed)
            if caught_by and missed:
                text += " (caught only by " + "; ".join(caught_by) + ")"
            outcomes.append(Outcome(m, caught, text, time.monotonic() - t0))
            with table.open("a") as out:
                out.write(f"| {m.name} | {m.file} | {text} | {time.monotonic() - t0:.0f} |\n")
            print(("caught" if caught else "SURVIVED") + f" ({time.monotonic() - t0:.0f} s)")
    except KeyboardInterrupt:
        print("\nmutation: interrupted; the scratch tree was restored")
        return 130
    # (No rebuild at the end: every mutant builds what it runs, so the scratch build left
    # by the last one is never used as it is.)

    width = max(len(o.mutant.name) for o in outcomes) if outcomes else 10
    print()
    print(f"| {'mutant':{width}s} | file | caught by | s |")
    print(f"|{'-' * (width + 2)}|------|-----------|---|")
    for o in outcomes:
        print(f"| {o.mutant.name:{width}s} | {o.mutant.file} | {o.caught_by} | {o.seconds:.0f} |")
    survivors = [o.mutant.name for o in outcomes if not o.caught]
    total = time.monotonic() - started
    print(
        f"\nmutation: {len(outcomes) - len(survivors)} of {len(outcomes)} mutants caught "
        f"in {total / 60:.1f} min"
    )
    if survivors:
        print("mutation: SURVIVED: " + ", ".join(survivors))
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
