"""Project automation. Every session installs against constraints.txt in a fresh venv.

python3 -m nox -s tests      # the test suite, against the three packages built as wheels
python3 -m nox -s demo       # the main job: both selectors with the pretrained policies, videos
python3 -m nox -s lint typecheck docs
python3 -m nox -s bench      # benchmarks (never in CI)
"""

from __future__ import annotations

import os
from pathlib import Path

import nox
from nox.command import CommandFailed

ROOT = Path(__file__).parent
CONSTRAINTS = str(ROOT / "constraints.txt")
PACKAGES = [
    ROOT / "packages" / "occluded-grasp-env",
    ROOT / "packages" / "occluded-grasp-agents",
    ROOT / "packages" / "policy-selector",
]
SOURCES = [str(p / "src") for p in PACKAGES]
#: Maintainers' commands, benchmarks and the experiments' one-off tools: linted and type-checked too.
TOOLS = [str(ROOT / folder) for folder in ("scripts", "benchmarks", "experiments")]
TEST_EXTRAS = ["pytest", "hypothesis", "stable-baselines3"]
ENV = {"MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"), "PYTHONWARNINGS": "default"}

nox.options.default_venv_backend = "venv"
nox.options.sessions = ["tests", "lint", "typecheck"]
nox.options.error_on_missing_interpreters = True


def pip(session: nox.Session, *args: str) -> None:
    session.install("--constraint", CONSTRAINTS, *args)


def install_project(session: nox.Session, *extra: str) -> None:
    """Build the three packages as wheels and install them (not editable), as a user would.

    torch goes first so that nothing resolves a CUDA build; a missing package-data entry then
    shows up as a failing import or test here, not on a user's machine.
    """
    pip(session, "torch")
    pip(session, "hatchling", "editables")
    wheel_dir = Path(session.create_tmp()) / "wheels"
    if wheel_dir.exists():
        for old in wheel_dir.glob("*.whl"):
            old.unlink()
    session.run(
        "python",
        "-m",
        "pip",
        "wheel",
        "--quiet",
        "--no-deps",
        "--no-build-isolation",
        "--wheel-dir",
        str(wheel_dir),
        *map(str, PACKAGES),
    )
    wheels = sorted(str(w) for w in wheel_dir.glob("*.whl"))
    pip(session, *wheels, *extra)


@nox.session(python="3.11")
def tests(session: nox.Session) -> None:
    """pytest over every package, against the installed wheels."""
    install_project(session, *TEST_EXTRAS)
    args = session.posargs or [str(p / "tests") for p in PACKAGES]
    # Run from a scratch folder so the sources in packages/*/src can never shadow the wheels.
    with session.chdir(session.create_tmp()):
        try:
            session.run(
                "python",
                "-m",
                "pytest",
                "-c",
                str(ROOT / "pyproject.toml"),
                "--rootdir",
                str(ROOT),
                *args,
                env=ENV,
            )
        except CommandFailed as err:
            if err.return_code == 5:  # pytest's "no tests ran" is a broken test run, not a pass
                session.error("pytest collected no tests: the test paths or markers are wrong")
            raise


@nox.session(python="3.11")
def lint(session: nox.Session) -> None:
    """ruff lint and format check."""
    pip(session, "ruff")
    session.run("ruff", "check", ".")
    session.run("ruff", "format", "--check", ".")


@nox.session(python="3.11")
def typecheck(session: nox.Session) -> None:
    """mypy over every package's sources."""
    install_project(session, "mypy", *TEST_EXTRAS)
    session.run("mypy", *SOURCES, *TOOLS, env=ENV)


@nox.session(python="3.11")
def demo(session: nox.Session) -> None:
    """The main job: both selectors over the pretrained policies on the three situations, to out/demo."""
    install_project(session)
    out = session.posargs[0] if session.posargs else str(ROOT / "out" / "demo")
    session.run("policy-selector", "demo", "--out", out, env=ENV)


@nox.session(python="3.11")
def bench(session: nox.Session) -> None:
    """Benchmarks (never in CI), written to docs/experiments/data: env throughput against the
    physics floor, the physics checks, and the training loop against bare updates and env steps."""
    install_project(session)
    out = ROOT / "docs" / "experiments" / "data"
    bench = ROOT / "benchmarks"
    session.run("python", str(bench / "bench_env.py"), "--json", str(out / "bench-env.json"), env=ENV)
    session.run("python", str(bench / "check_physics.py"), env=ENV)
    for threads in ("1", "2"):
        json_out = str(out / f"bench-agents-{threads}-threads.json")
        session.run(
            "python", str(bench / "bench_agents.py"), "--threads", threads, "--json", json_out, env=ENV
        )


@nox.session(python="3.11")
def docs(session: nox.Session) -> None:
    """Build the documentation site strictly (warnings are errors)."""
    pip(session, "mkdocs-material", "mkdocstrings[python]")
    session.run(
        "mkdocs", "build", "--strict", "--site-dir", str(ROOT / "site"), env={"NO_MKDOCS_2_WARNING": "1"}
    )
