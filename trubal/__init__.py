"""trubal: a re-creation of Cundall's TRUBAL 1.51 discrete element program for spheres in a
periodic cell, with a Reynolds-equation pore-fluid lubrication plugin."""

__version__ = "0.1.0"


KERNEL_PACKAGES = ("engine", "lubrication")   # the subpackages that hold numba kernels


def _compiled_kernel_cache():
    """Keep numba's compiled kernels in a folder named by a hash of trubal's own sources.

    Numba checks only the file of a cached function, so a kernel that calls a kernel in another
    file (the step loop calls the contact law, the lubrication pass, ...) would keep a stale
    compiled copy after that other file changed.  One folder per source state makes any change
    recompile, and a second start with unchanged sources is quick.  NUMBA_CACHE_DIR, when set
    by the user, wins."""
    import hashlib
    import os
    import sys
    if "NUMBA_CACHE_DIR" in os.environ:
        return
    here = os.path.dirname(os.path.abspath(__file__))
    h = hashlib.sha256(__version__.encode())
    for sub in KERNEL_PACKAGES:
        for folder, dirs, files in sorted(os.walk(os.path.join(here, sub))):
            dirs[:] = sorted(d for d in dirs if not d.startswith(("_", ".")))
            for f in sorted(files):
                if f.endswith(".py"):
                    with open(os.path.join(folder, f), "rb") as fh:
                        h.update(os.path.relpath(os.path.join(folder, f), here).encode())
                        h.update(fh.read())
    base = os.environ.get("TRUBAL_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"),
        "trubal")
    path = os.path.join(base, "kernels", h.hexdigest()[:16])
    os.environ["NUMBA_CACHE_DIR"] = path
    if "numba" in sys.modules:   # numba read its settings already: tell it directly
        sys.modules["numba"].config.CACHE_DIR = path


_compiled_kernel_cache()


def _thread_wake_up():
    """Let numba's OpenMP worker threads spin briefly between parallel regions.

    A step runs parallel and serial parts in turn, some tens of microseconds apart.  Left to
    itself, libgomp here counts numba's pool as more threads than CPUs and puts idle workers to
    sleep almost at once, so every parallel region paid a wake-up: the 300-sphere lubricated
    triaxial ran at 198 us per step, and at 179 with the workers spinning.  300,000 spins
    (libgomp's documented default, well under a millisecond) are set unless the user chose."""
    import os
    os.environ.setdefault("GOMP_SPINCOUNT", "300000")


_thread_wake_up()


def _concurrent_threading_layer():
    """Ask numba for a threading layer that runs every part of a parallel loop at once.

    The step loop runs a whole run as one parallel loop whose threads meet at barriers
    (engine/stepper.py), which needs every part on a thread of its own: OpenMP and numba's
    workqueue do that, TBB may queue two parts on one thread.  Numba's own order tries TBB
    first, so on a machine where some other package installed libtbb every run fell back to a
    parallel loop per phase (three thread starts a step).  Ours tries OpenMP, then workqueue,
    then TBB; NUMBA_THREADING_LAYER or NUMBA_THREADING_LAYER_PRIORITY set by the user win."""
    import os
    import sys
    if "NUMBA_THREADING_LAYER" in os.environ or "NUMBA_THREADING_LAYER_PRIORITY" in os.environ:
        return
    os.environ["NUMBA_THREADING_LAYER_PRIORITY"] = "omp workqueue tbb"
    if "numba" in sys.modules:   # numba read its settings already: tell it directly
        sys.modules["numba"].config.THREADING_LAYER_PRIORITY = ["omp", "workqueue", "tbb"]


_concurrent_threading_layer()
