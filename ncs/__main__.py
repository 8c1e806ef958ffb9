import faulthandler
import signal

# a role that holds up the start of `ncs up` is asked where it is: SIGUSR1 writes every Python
# thread's stack to its stderr, which the launcher's report quotes (ncs.runtime.launcher)
if hasattr(signal, "SIGUSR1"):
    faulthandler.register(signal.SIGUSR1, all_threads=True)

from ncs.cli.main import entry  # after the handler, so a hang in the imports shows too

entry()
