"""Ray-traced backend on Sionna RT (issue 4). Only the LLVM discovery exists so far.

Nothing here imports sionna, mitsuba or drjit at module import time.
"""
