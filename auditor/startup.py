"""When the command line started: the first auditor code a command runs imports this module."""

import time

T_START = time.perf_counter()  # start-up (`check --profile`) is counted from here

#: True in the console script's own process (:func:`auditor.cli.run`), which ends when its command
#: does; False for in-process callers of :func:`auditor.cli.main` (tests, a program), whose process
#: goes on after it.
WHOLE_PROCESS = False
