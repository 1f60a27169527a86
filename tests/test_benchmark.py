"""The benchmark script: its alternatives agree with tracker, and its quick table has every row."""

import importlib.util
import subprocess
import sys

import pytest
from problems import ROOT

spec = importlib.util.spec_from_file_location("benchmark", ROOT / "scripts" / "benchmark.py")
benchmark = importlib.util.module_from_spec(spec)
spec.loader.exec_module(benchmark)


@pytest.mark.slow
@pytest.mark.parametrize("index", [0, 1])
def test_alternatives_agree_with_tracker(index):
    """Pinocchio's Jacobian/Hessian route (orders 1-2), finite differences of Pinocchio (1-5),
    SymPy (1-3) and, where installed, Robotics Toolbox (1-5) give tracker's d^p P/dλ^p: the
    comparison in the benchmark is between correct results."""
    problem = benchmark.problems()[index]
    diffs = benchmark.check_agreement(problem)
    tools = {tool for tool, _ in diffs}
    assert {"pinocchio", "fd", "sympy"} <= tools
    for (tool, order), diff in diffs.items():
        assert diff < (1e-12 if tool in ("pinocchio", "sympy", "rtb") else 1e-6), (tool, order, diff)


def test_rtb_agrees_where_installed():
    pytest.importorskip("roboticstoolbox", reason="Robotics Toolbox is the optional bench extra")
    diffs = benchmark.check_agreement(benchmark.problems()[0], tools=("rtb",))
    assert diffs and max(diffs.values()) < 1e-12


@pytest.mark.slow
def test_quick_benchmark_prints_every_row():
    proc = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "benchmark.py"), "--quick"], capture_output=True, text=True, timeout=900
    )
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    for robot in ("spatial_3r", "ur5[:3]"):
        orders = [int(line.split()[1]) for line in lines if line.startswith(robot)]
        assert orders == list(benchmark.ORDERS), (robot, orders)
    assert "growth of tracker's time" in proc.stdout and "N =  10000" in proc.stdout
