"""The kernel's numba cache is emptied when any kernel source differs from the one it was built from."""
import os

from headneck_ros import kernel_cache


def test_a_changed_kernel_source_empties_the_cache(tmp_path, monkeypatch):
    for package in kernel_cache.KERNEL_PACKAGES:
        (tmp_path / package / "__pycache__").mkdir(parents=True)
        (tmp_path / package / "a.py").write_text("x = 1\n")
        (tmp_path / package / "__pycache__" / "a.f-1.py311.nbi").write_text("index")
        (tmp_path / package / "__pycache__" / "a.f-1.py311.1.nbc").write_text("code")
        (tmp_path / package / "__pycache__" / "a.cpython-311.pyc").write_text("bytecode")
    monkeypatch.setattr(kernel_cache, "_HERE", str(tmp_path))
    monkeypatch.setattr(kernel_cache, "_checked", False)
    assert kernel_cache.ensure_consistent() is True           # no stamp yet: emptied
    assert sorted(os.listdir(tmp_path / "forces" / "__pycache__")) == ["a.cpython-311.pyc"]
    (tmp_path / "forces" / "__pycache__" / "a.g-1.py311.nbi").write_text("index")
    monkeypatch.setattr(kernel_cache, "_checked", False)
    assert kernel_cache.ensure_consistent() is False          # same sources: kept
    assert (tmp_path / "forces" / "__pycache__" / "a.g-1.py311.nbi").exists()
    (tmp_path / "dynamics" / "a.py").write_text("x = 2\n")   # one file of the other package changed
    monkeypatch.setattr(kernel_cache, "_checked", False)
    assert kernel_cache.ensure_consistent() is True
    assert not (tmp_path / "forces" / "__pycache__" / "a.g-1.py311.nbi").exists()


def test_an_impact_run_reuses_the_step_compiled_for_the_equilibrium():
    # one argument-type signature for the no-load equilibrium and the impact runs: a second one
    # would cost another ~35 s of compilation at the first impact of every fresh install
    import subprocess
    import sys
    code = ("from headneck_ros.model import load_model\n"
            "from headneck_ros.simulation import Simulator\n"
            "from headneck_ros.impact import scenario_load\n"
            "from headneck_ros.dynamics import step\n"
            "sim = Simulator(load_model())\n"
            "run = sim.start(scenario_load('frontal'), post_impact_dt=2e-5, kinematics_period=1e-4)\n"
            "run.advance(2e-3); run.snapshot()\n"
            "print(len(step.integrate.signatures))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split()[-1] == "1"
