"""Pinned mutants: plausible wrong physics that the suite must keep failing on.

The full mutation run (``mutmut run``, docs/mutation.md) is too slow for every CI run.
This file is the part that runs every time: each entry is one wrong line (a survivor of
an earlier mutation run, or a mistake a reviewer tried by hand) applied to a copy of
the package; the named tests, run on that copy in a fresh interpreter, must fail. A
test that stops catching its mutant (weakened, or its expected value now taken from
the code under test) fails here, naming the mutant and the physics it stands for.

Cost: about 3 s per mutant (a fresh interpreter and the named tests only).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Mutant:
    path: str  # file of the package, from the repository root
    old: str  # exact text, found once in the file
    new: str
    physics: str  # what the mutant gets wrong, and the source of the right value
    tests: tuple[str, ...]  # the tests that must fail on it (pytest node ids)

    @property
    def id(self) -> str:
        return f"{Path(self.path).stem}:{self.physics.split(':')[0]}"


MUTANTS = (
    Mutant("fmcw_sim/_src/radar.py", "constants.k * 290.0 *", "constants.k * 300.0 *",
           "noise reference temperature: T0 = 290 K (IEEE Std 145), 0.15 dB",
           ("tests/test_radar_model.py::test_thermal_noise_per_sample_is_k_t0_f_bn_at_290_kelvin",)),
    Mutant("fmcw_sim/_src/radar.py", "return (np.arange(n) - n // 2) * self.velocity_resolution_mps",
           "return (np.arange(n) - (n - 1) // 2) * self.velocity_resolution_mps",
           "Doppler axis for odd sizes: numpy's fftshift puts zero at N // 2 (one bin off for odd N)",
           ("tests/test_radar_model.py::test_velocity_axis_is_the_shifted_fft_frequencies_for_odd_and_even_sizes",)),
    Mutant("fmcw_sim/_src/radar.py", "bn = self.sample_rate_hz if self.sampling == \"complex\" else self.sample_rate_hz / 2.0",
           "bn = self.sample_rate_hz",
           "noise bandwidth of a real ADC: f_s / 2, one Nyquist band (3 dB)",
           ("tests/test_radar_model.py::test_thermal_noise_per_sample_is_k_t0_f_bn_at_290_kelvin",)),
    Mutant("fmcw_sim/_src/radar.py", "return constants.c / (2.0 * self.bandwidth_hz)",
           "return constants.c / (2.0 * self.bandwidth_hz) * 1.01",
           "range bin: c / (2 B) (Richards eq. 4.84), 1 %",
           ("tests/test_radar_model.py::test_range_axis_and_unambiguous_range",)),
)


def _copy_tree(dst: Path) -> None:
    for name in ("fmcw_sim", "tests", "scenes"):
        shutil.copytree(ROOT / name, dst / name, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", dst / "pyproject.toml")


def _run(tree: Path, tests: tuple[str, ...]) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(tree), PYTHONDONTWRITEBYTECODE="1")
    return subprocess.run([sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *tests],
                          cwd=tree, env=env, capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def tree(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("mutant-tree")
    _copy_tree(path)
    return path


def test_the_named_tests_pass_on_the_unmutated_copy(tree):
    """The harness itself: the copy is the package the subprocess imports, and the
    named tests pass on it (else a 'killed' mutant would mean nothing)."""
    out = subprocess.run([sys.executable, "-c", "import fmcw_sim; print(fmcw_sim.__file__)"], cwd=tree,
                         env=dict(os.environ, PYTHONPATH=str(tree)), capture_output=True, text=True)
    assert Path(out.stdout.strip()).resolve().is_relative_to(tree.resolve()), out.stdout + out.stderr
    tests = tuple(sorted({t for m in MUTANTS for t in m.tests}))
    res = _run(tree, tests)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-2000:]


@pytest.mark.parametrize("mutant", MUTANTS, ids=lambda m: m.id)
def test_mutant_is_killed(mutant, tree):
    src = tree / mutant.path
    text = src.read_text()
    assert text.count(mutant.old) == 1, f"{mutant.path}: the mutated text is no longer found once: update MUTANTS"
    src.write_text(text.replace(mutant.old, mutant.new))
    try:
        res = _run(tree, mutant.tests)
    finally:
        src.write_text(text)
    assert res.returncode == 1, (f"the mutant survived ({mutant.physics}): {mutant.path}: {mutant.old!r} -> "
                                 f"{mutant.new!r}\n" + res.stdout[-2000:] + res.stderr[-1000:])
