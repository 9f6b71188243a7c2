"""Finding libLLVM for Dr.Jit's CPU backend (NOTES.md §5: LLVM 19 or newer)."""

from __future__ import annotations

from pathlib import Path

import pytest

from fmcw_sim._src.raytrace import llvm


@pytest.mark.parametrize("name, major", [
    ("libLLVM.so.19.1", 19), ("libLLVM-15.so.1", 15), ("libLLVM-14.0.6.so.1", 14), ("libLLVM-20.so", 20),
    ("libLLVM.so", None), ("libLLVM-19.dylib", 19), ("libLLVMSupport.a", None),
])
def test_version_from_the_file_name(name, major):
    assert llvm.llvm_major(name) == major


@pytest.fixture
def libs(tmp_path, monkeypatch):
    monkeypatch.delenv(llvm.ENV_VAR, raising=False)
    monkeypatch.delenv("CONDA_PREFIX", raising=False)

    def make(*names):
        for n in names:
            (tmp_path / n).write_bytes(b"\x7fELF")
        return (str(tmp_path),)
    return make


def test_picks_the_newest_suitable_library(libs):
    dirs = libs("libLLVM-15.so.1", "libLLVM.so.19.1", "libLLVM.so.20.1")
    assert llvm.find_libllvm(search_dirs=dirs).endswith("libLLVM.so.20.1")


def test_only_old_llvm_is_a_clear_error(libs):
    dirs = libs("libLLVM-15.so.1", "libLLVM-14.so")
    with pytest.raises(llvm.RayTracingUnavailable) as info:
        llvm.find_libllvm(search_dirs=dirs)
    msg = str(info.value)
    assert "LLVM 15" in msg and "libllvm19" in msg and llvm.ENV_VAR in msg


def test_environment_variable_wins_and_is_checked(libs, tmp_path, monkeypatch):
    dirs = libs("libLLVM.so.19.1", "libLLVM-15.so.1")
    monkeypatch.setenv(llvm.ENV_VAR, str(tmp_path / "libLLVM-15.so.1"))
    with pytest.raises(llvm.RayTracingUnavailable, match="is LLVM 15"):
        llvm.find_libllvm(search_dirs=dirs)
    monkeypatch.setenv(llvm.ENV_VAR, str(tmp_path / "missing.so"))
    with pytest.raises(llvm.RayTracingUnavailable, match="is not a file"):
        llvm.find_libllvm(search_dirs=dirs)
    monkeypatch.setenv(llvm.ENV_VAR, str(tmp_path / "libLLVM.so.19.1"))
    assert llvm.configure_llvm(search_dirs=dirs).endswith("libLLVM.so.19.1")


def test_configure_sets_the_variable(libs, monkeypatch):
    import os

    monkeypatch.setenv(llvm.ENV_VAR, "")  # records the original state, so that teardown restores it ...
    monkeypatch.delenv(llvm.ENV_VAR)  # ... whatever configure_llvm sets below
    dirs = libs("libLLVM.so.19.1")
    path = llvm.configure_llvm(search_dirs=dirs)
    assert os.environ[llvm.ENV_VAR] == path


def test_render_without_a_usable_libllvm_fails_cleanly(tmp_path):
    """No libLLVM (and the CPU asked for): one error line naming DRJIT_LIBLLVM_PATH, no output."""
    import os
    import subprocess
    import sys

    root = Path(__file__).resolve().parents[1]
    scene = tmp_path / "s.yaml"
    scene.write_text((root / "scenes" / "pedestrian_over_ground.yaml").read_text().replace(
        "raytrace:\n", "raytrace:\n  device: cpu\n"))
    env = {**os.environ, "DRJIT_LIBLLVM_PATH": str(tmp_path / "no-such-libLLVM.so")}
    out = subprocess.run([sys.executable, "-m", "fmcw_sim.cli", "render", str(scene), "-o", str(tmp_path / "o.h5"),
                          "--no-progress"], capture_output=True, text=True, env=env, cwd=root)
    assert out.returncode != 0
    lines = [ln for ln in out.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "DRJIT_LIBLLVM_PATH" in lines[0], out.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.yaml"]


def test_device_cuda_without_a_gpu_is_a_clear_error(tmp_path):
    """raytrace.device: cuda on a machine without CUDA: one error line, no output."""
    import os
    import subprocess
    import sys

    from fmcw_sim._src.raytrace.backend import _cuda_driver_present

    if _cuda_driver_present():
        pytest.skip("this machine has a CUDA driver")
    try:
        llvm.find_libllvm()
    except llvm.RayTracingUnavailable:
        pytest.skip("no libLLVM >= 19 here")
    root = Path(__file__).resolve().parents[1]
    scene = tmp_path / "s.yaml"
    text = (root / "scenes" / "pedestrian_over_ground.yaml").read_text()
    assert "\nraytrace:" not in text
    scene.write_text(text + "raytrace: {device: cuda}\n")
    out = subprocess.run([sys.executable, "-m", "fmcw_sim.cli", "render", str(scene), "-o", str(tmp_path / "o.h5"),
                          "--no-progress"], capture_output=True, text=True, cwd=root, env=dict(os.environ))
    assert out.returncode != 0
    lines = [ln for ln in out.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "raytrace.device" in lines[0] and "CUDA" in lines[0], out.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.yaml"]
