"""Scripts run by YADE's own interpreter (``launch.py``, ``shear.py``) and their numpy-only and
pure-Python helpers (``plan_io``, ``schedule``). The harness imports ``yade_scripts.schedule``
(the frame schedule both sides use); ``shear.py`` imports its helpers by module name from this
folder. Nothing here imports the harness."""
