"""What a sweep's worker imports before its first flight is start-up every worker pays (spawned fresh,
bench/sweep.py): the task function must not bring in the table's pandas (~0.5 s a worker)."""

import subprocess
import sys


def test_the_task_function_imports_no_pandas():
    code = "import sys; from mission.campaign.runner import fly_task; print('pandas' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"
