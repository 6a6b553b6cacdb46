"""Project automation. Every session installs against constraints.txt in a fresh venv.

python3 -m nox -s tests      # the test suite, against the three packages built as wheels
python3 -m nox -s demo       # the main job: both selectors with the pretrained policies, videos
python3 -m nox -s media      # the docs' animations and pictures, rendered from the pretrained policies
python3 -m nox -s lint typecheck docs
python3 -m nox -s bench      # benchmarks (never in CI)
python3 -m nox -s smoke      # the wheels on the other supported Pythons, a smoke subset
python3 -m nox -s dist       # sdists and wheels into dist/, twine check, sizes
"""

from __future__ import annotations

import os
import shutil
import subprocess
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
TEST_EXTRAS = [
    *("pytest", "hypothesis", "stable-baselines3", "build", "twine", "rliable"),
    *("wandb", "mlflow-skinny"),  # the optional loggers, which the tests run offline
    "ray",  # the cluster mode, which the tests run on a local Ray
]
#: The README's test command runs on this Python; ``smoke`` checks the wheels on the others.
MAIN_PYTHON = "3.11"
OTHER_PYTHONS = ["3.12", "3.13"]
SMOKE_TESTS = str(ROOT / "packages" / "policy-selector" / "tests" / "test_smoke.py")
ENV = {"MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"), "PYTHONWARNINGS": "default"}


def _expose_pyenv_interpreters() -> None:
    """Let nox find ``python3.12`` and ``python3.13`` where pyenv installed them.

    pyenv's shims run only the versions ``PYENV_VERSION`` (or the global setting) names, and a
    shim started this Python with ``PYENV_VERSION`` set to one version; a shim for another
    installed version then fails, and nox would report it as missing. The versions already
    named stay first.
    """
    if shutil.which("pyenv") is None:
        return
    listed = subprocess.run(["pyenv", "versions", "--bare"], capture_output=True, text=True, check=False)
    wanted = (MAIN_PYTHON, *OTHER_PYTHONS)
    found = [v for v in listed.stdout.split() if any(v == w or v.startswith(w + ".") for w in wanted)]
    named = [v for v in os.environ.get("PYENV_VERSION", "").split(":") if v]
    versions = named + [v for v in found if v not in named]
    if versions:
        os.environ["PYENV_VERSION"] = ":".join(versions)


_expose_pyenv_interpreters()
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


def run_pytest(session: nox.Session, *args: str) -> None:
    """pytest against the installed wheels; pytest's "no tests ran" is a broken run, not a pass."""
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
            if err.return_code == 5:
                session.error("pytest collected no tests: the test paths or markers are wrong")
            raise


@nox.session(python=MAIN_PYTHON)
def tests(session: nox.Session) -> None:
    """pytest over every package, against the installed wheels."""
    install_project(session, *TEST_EXTRAS)
    run_pytest(session, *(session.posargs or [str(p / "tests") for p in PACKAGES]))


@nox.session(python=OTHER_PYTHONS)
def smoke(session: nox.Session) -> None:
    """The three wheels on another supported Python: make, reset, step, load_policy, a selector episode.

    torch 2.13.0 has a CPU build on this project's machines for Python 3.11 only; on other
    Pythons pip takes PyPI's (CUDA) build, which runs on the CPU as well (about 2.6 GB).
    """
    install_project(session, "pytest")
    run_pytest(session, SMOKE_TESTS)


@nox.session(python=MAIN_PYTHON)
def dist(session: nox.Session) -> None:
    """An sdist and a wheel per package into dist/ (each wheel built from its sdist), checked by twine."""
    pip(session, "build", "twine", "hatchling")
    out = ROOT / "dist"
    out.mkdir(exist_ok=True)
    for old in [*out.glob("*.whl"), *out.glob("*.tar.gz")]:
        old.unlink()
    for package in PACKAGES:
        session.run("python", "-m", "build", "--no-isolation", "--outdir", str(out), str(package))
    built = sorted([*out.glob("*.whl"), *out.glob("*.tar.gz")])
    session.run("python", "-m", "twine", "check", "--strict", *map(str, built))
    for path in built:
        session.log(f"{path.name}: {path.stat().st_size / 1e6:.2f} MB")


@nox.session(python=MAIN_PYTHON)
def lint(session: nox.Session) -> None:
    """ruff lint and format check."""
    pip(session, "ruff")
    session.run("ruff", "check", ".")
    session.run("ruff", "format", "--check", ".")


@nox.session(python=MAIN_PYTHON)
def typecheck(session: nox.Session) -> None:
    """mypy over every package's sources."""
    install_project(session, "mypy", *TEST_EXTRAS)
    session.run("mypy", *SOURCES, *TOOLS, env=ENV)


@nox.session(python=MAIN_PYTHON)
def demo(session: nox.Session) -> None:
    """The main job: both selectors over the pretrained policies on the three situations, to out/demo."""
    install_project(session)
    out = session.posargs[0] if session.posargs else str(ROOT / "out" / "demo")
    session.run("policy-selector", "demo", "--out", out, env=ENV)


#: The docs' pictures and animations that ``media`` rewrites: demo file -> docs/images file.
DOCS_MEDIA = {
    "ground.gif": "ground.gif",
    "side.gif": "side.gif",
    "none.gif": "none.gif",
    "montage.png": "selector-demo.png",
}


@nox.session(python=MAIN_PYTHON)
def media(session: nox.Session) -> None:
    """The docs' images from the pretrained policies: one demo episode per scenario as GIFs, the
    size selector's montage and the tasks' start picture, into docs/images."""
    install_project(session)
    out = ROOT / "out" / "media"
    images = ROOT / "docs" / "images"
    session.run(*("policy-selector", "demo", "--out", str(out), "--episodes", "1", "--size", "256"), env=ENV)
    for produced, published in DOCS_MEDIA.items():
        shutil.copyfile(out / produced, images / published)
    session.run("python", str(ROOT / "scripts" / "render_picture.py"), str(images / "tasks.png"), env=ENV)


@nox.session(python=MAIN_PYTHON)
def bench(session: nox.Session) -> None:
    """Benchmarks (never in CI), written to docs/experiments/data: env throughput against the
    physics floor (single and batched), the physics checks, scale-out (collectors, Ray, sweeps),
    the CrossQ update's speed-ups, and the training loop against bare updates and env steps."""
    install_project(session, "ray", "rliable", "pandas<3")  # the scale-out sweeps need both
    out = ROOT / "docs" / "experiments" / "data"
    bench = ROOT / "benchmarks"
    session.run("python", str(bench / "bench_env.py"), "--json", str(out / "bench-env.json"), env=ENV)
    vector_json = str(out / "bench-vector.json")
    session.run("python", str(bench / "bench_vector.py"), "--repeats", "5", "--json", vector_json, env=ENV)
    session.run("python", str(bench / "check_physics.py"), env=ENV)
    json_out = str(out / "bench-scaleout.json")
    session.run("python", str(bench / "bench_scaleout.py"), "--json", json_out, env=ENV)
    json_out = str(out / "bench-crossq-update.json")
    session.run("python", str(bench / "bench_crossq_update.py"), "--json", json_out, env=ENV)
    # The base settings, then Ground's default recipe (three updates per env step, the
    # curriculum), each at one and two threads.
    ground = (
        "--recipe",
        "ground-curriculum",
        "--env-id",
        "OccludedGrasp-Ground-v1",
        "--steps",
        "1200",
    )
    for prefix, options in (("", ()), ("ground-curriculum-", ground)):
        for threads in ("1", "2"):
            json_out = str(out / f"bench-agents-{prefix}{threads}-threads.json")
            args = (*options, "--threads", threads, "--json", json_out)
            session.run("python", str(bench / "bench_agents.py"), *args, env=ENV)


@nox.session(python=MAIN_PYTHON)
def docs(session: nox.Session) -> None:
    """Build the documentation site strictly (warnings are errors)."""
    pip(session, "mkdocs-material", "mkdocstrings[python]")
    session.run(
        "mkdocs", "build", "--strict", "--site-dir", str(ROOT / "site"), env={"NO_MKDOCS_2_WARNING": "1"}
    )
