"""gnc-cosim: closed-loop GNC co-simulator of an autonomous electric car."""

import os as _os

# numpy's and scipy's OpenBLAS each start a worker thread per core, and each worker spins for about
# 0.1 s of CPU when its library loads (and after every threaded call). The matrices here are 3x3 to a
# few hundred rows, never worth a second thread; on a machine of few cores that CPU is what SUMO's net
# load and the nodes' set-up need, in every process of a run. A value the user set stands.
_os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

__version__ = "0.1.0"
