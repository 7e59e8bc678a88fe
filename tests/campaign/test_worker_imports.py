"""What a sweep's worker imports before its first flight is start-up every worker pays (spawned fresh,
bench/sweep.py): the task function must not bring in the table's pandas (~0.5 s a worker), nor
scipy.stats (~1 s: the report's statistics and a Latin hypercube's sampling), nor does flying a task."""

import subprocess
import sys


def test_the_task_function_imports_no_pandas():
    code = "import sys; from mission.campaign.runner import fly_task; print('pandas' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"


def test_a_worker_flies_its_task_without_scipy_stats():
    code = ("import sys; from mission.campaign.runner import fly_task, tasks_of\n"
            "from mission.campaign.spec import parse\n"
            "sweep = parse('trial = \"hover-over-fan\"\\ncontrollers = [\"thrust\"]\\nseeds = 1\\n[axes]\\n\"fan.jet.test_speed\" = [4.5]\\n')\n"
            "print('scipy.stats' in sys.modules, end=' ')\n"
            "rows = fly_task(tasks_of(sweep)[0])\n"
            "print('scipy.stats' in sys.modules, len(rows))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["False", "False", "1"]
