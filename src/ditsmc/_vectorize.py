"""One LLVM setting for the compiled kernels: allow the runtime alias checks their loops need.

numba passes arrays to LLVM without ``noalias``, so a loop over runs that writes some rows and
reads others vectorizes only behind runtime checks that the rows do not overlap.  The law's
control phase (:func:`ditsmc.controllers._compiled._control_phase`) writes 18 output rows and
reads about 50 parameter, memory and work rows: about 1,050 checks, past LLVM's default limit
of 128 (``-vectorize-memory-check-threshold``), so it ran one run at a time.  Raised to 2,048,
it runs four runs per AVX2 instruction; the checks are evaluated once per loop entry (a few
cycles per run in a batch block) and skipped below the vector width (a single run).

Vectorizing changes no result bit: without fast-math LLVM vectorizes only element-wise
arithmetic (no reassociated reductions), and a vector IEEE operation rounds each lane as the
scalar one does.  The option is process-wide (as numba's own ``-vector-library=SVML``); it must
be set before the kernels compile, so the modules that define them import this one first.
Cached kernels compiled without it (numba's cache does not key on LLVM options) run the old
scalar code until their source files change or the cache is cleared.
"""

from __future__ import annotations

import llvmlite.binding as _llvm

MEMORY_CHECK_THRESHOLD = 2048

_llvm.set_option("ditsmc", f"-vectorize-memory-check-threshold={MEMORY_CHECK_THRESHOLD}")
