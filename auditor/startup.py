"""When the command line started: the first auditor code a command runs imports this module."""

import time

T_START = time.perf_counter()  # start-up (`check --profile`) is counted from here
