import gc

from flightstack.cli import main

code = main()
# the process ends here: the interpreter's last garbage collection would walk every object numba,
# scipy and matplotlib made (~0.7 s of a vehicle's exit, which a trial waits for); the commands
# close their own files and logs, so nothing waits on it
gc.freeze()
raise SystemExit(code)
