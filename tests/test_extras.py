"""The optional parts (legsim.extras): the core runs without any extra installed, and each part
used without its extra is a clear error naming the extra (exit 2 from the CLI, no traceback).

Each case runs in a fresh interpreter where the extras' packages cannot be imported
(``sys.modules[name] = None`` makes ``import name`` raise ImportError)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from legsim.extras import EXTRAS, MissingExtra, require

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "paper_quadruped.toml"
#: every package an extra installs, and the modules they are imported as
BLOCKED = (
    "optuna",
    "cmaes",
    "dask",
    "distributed",
    "cloudpickle",
    "gymnasium",
    "pinocchio",
    "stable_baselines3",
    "torch",
)


def without_extras(code: str, cwd: Path) -> subprocess.CompletedProcess:
    prelude = f"import sys\nfor _m in {BLOCKED!r}:\n    sys.modules[_m] = None\n"
    return subprocess.run([sys.executable, "-c", prelude + code], capture_output=True, text=True, cwd=cwd, timeout=300)


def test_require_names_the_extra_of_a_missing_package():
    assert require("math", "gym", "x").sqrt(4.0) == 2.0
    with pytest.raises(
        MissingExtra,
        match=r"legsim optimize needs the Python package 'no_such_module_xyz', "
        r"which is not installed: pip install 'legsim\[optimize\]'",
    ):
        require("no_such_module_xyz", "optimize", "legsim optimize")
    import tomllib
    from pathlib import Path

    pyproject = tomllib.loads((Path(__file__).resolve().parents[1] / "pyproject.toml").read_text())
    assert set(EXTRAS) == set(pyproject["project"]["optional-dependencies"]) - {"all", "test"}


def test_the_core_runs_without_any_extra(tmp_path):
    code = (
        f"import legsim, legsim.cli\n"
        f"r = legsim.simulate(legsim.load_config({str(EXAMPLE)!r}, ['simulation.progress=false', "
        f"'simulation.duration=0.2']))\n"
        f"r.save({str(tmp_path / 'run')!r})\n"
        f"print(r.status)\n"
    )
    out = without_extras(code, tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"


@pytest.mark.parametrize(
    "args, extra",
    [
        (
            [
                "optimize",
                str(EXAMPLE),
                "--param",
                "gait.trot.frequency=1:2",
                "--objective",
                "maximize distance_m",
                "--trials",
                "1",
                "--workers",
                "1",
            ],
            "optimize",
        ),
        (["sweep", str(EXAMPLE), "--param", "gait.trot.frequency=1,2", "--scheduler", "tcp://127.0.0.1:1"], "cluster"),
    ],
)
def test_a_command_without_its_extra_says_which_to_install(tmp_path, args, extra):
    code = f"from legsim.cli import main\nsys.argv = ['legsim', *{args!r}, '--out', {str(tmp_path / 'o')!r}]\nmain()\n"
    out = without_extras(code, tmp_path)
    assert out.returncode == 2, (out.stdout, out.stderr)
    assert f"pip install 'legsim[{extra}]'" in out.stderr and "Traceback" not in out.stderr, out.stderr


def test_the_gymnasium_module_without_its_extra_says_which_to_install(tmp_path):
    out = without_extras("import legsim.gym\n", tmp_path)
    assert out.returncode == 1
    assert "MissingExtra: legsim.gym needs the Python package 'gymnasium'" in out.stderr
    assert "pip install 'legsim[gym]'" in out.stderr


def test_the_ppo_example_without_its_extra_says_which_to_install(tmp_path):
    """examples/train_ppo.py with Gymnasium but without Stable-Baselines3: exit 2 naming legsim[rl]."""
    code = (
        "import sys, runpy\n"
        "sys.modules['stable_baselines3'] = None\n"
        f"sys.argv = ['train_ppo.py', '--timesteps', '1', '--out', {str(tmp_path / 'ppo')!r}]\n"
        f"runpy.run_path({str(ROOT / 'examples' / 'train_ppo.py')!r}, run_name='__main__')\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert out.returncode == 2, out.stderr
    assert "pip install 'legsim[rl]'" in out.stderr and "Traceback" not in out.stderr, out.stderr
