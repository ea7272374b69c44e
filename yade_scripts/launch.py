"""Run a YADE script without YADE's launcher (no TCP prompt, no XML-RPC server).

Usage (YADE's own interpreter, e.g. Debian's /usr/bin/python3.11)::

    python3.11 yade_scripts/launch.py yade_scripts/shear.py PLAN.json

The standard launcher (``yade -x``) always starts a Python prompt server and an info server bound
to all interfaces (docs/yade_step.md §10). This wrapper does what the launcher does for a script,
minus the servers: one OpenMP thread (set before ``import yade``), YADE's package folder on
``sys.path`` (``HARNESS_YADE_PYDIR``, default the Debian path), the script's own folder first on
``sys.path`` (as ``python SCRIPT.py`` does; shear.py imports plan_io and schedule by name),
``from yade import *``, ``from yade.utils import *`` and ``from math import *`` in the script's
globals, and ``sys.argv = [script, *args]``. A Python exception ends the process with exit code 1
and the traceback on stderr.
"""
import builtins
import os
import runpy
import sys

DEFAULT_PYDIR = "/usr/lib/x86_64-linux-gnu/yade-double/py"


def main(argv):
    if len(argv) < 2:
        sys.stderr.write("usage: launch.py SCRIPT.py [ARGS...]\n")
        return 2
    script = os.path.abspath(argv[1])
    # Before yade (and its OpenMP runtime) is loaded; the launcher's default is -j1 as well.
    os.environ["OMP_NUM_THREADS"] = "1"
    pydir = os.environ.get("HARNESS_YADE_PYDIR") or DEFAULT_PYDIR
    if pydir not in sys.path:
        sys.path.insert(0, pydir)
    # the script's folder first, as `python SCRIPT.py` does (its helper modules, by name)
    sys.path.insert(0, os.path.dirname(script))
    import yade  # noqa: F401  (boots the C++ core, no servers)
    import yade.config  # noqa: F401
    import yade.runtime
    import yade.utils  # noqa: F401
    sys.argv = yade.runtime.argv = [script] + list(argv[2:])
    names = {}
    exec("from yade import *\nfrom yade.utils import *\nfrom math import *\n", names)
    # YADE publishes engine labels as attributes of the *module* __builtins__ (the launcher runs
    # scripts in the real __main__, where __builtins__ is the module, not its dict).
    names["__builtins__"] = builtins
    names["yade"] = yade
    # run_name '__main__': runpy installs the script's module as sys.modules['__main__'] while it
    # runs, which is where PyRunner looks up its command's names (e.g. 'ctrl()').
    runpy.run_path(script, init_globals=names, run_name="__main__")
    return 0


if __name__ == "__main__":
    try:
        rc = main(sys.argv)
    except SystemExit:
        raise
    except BaseException:  # a Python error (or a C++ exception surfaced as one)
        import traceback

        traceback.print_exc()
        sys.stderr.flush()
        os._exit(1)
    sys.stdout.flush()
    sys.stderr.flush()
    # YADE's C++ singletons can misbehave in interpreter teardown; end without it.
    os._exit(rc)
