"""Three LLVM settings for the compiled kernels: the runtime alias checks their loops need,
512-bit vectors where the CPU has AVX-512 (:func:`prefer_512_bit_vectors`), and a fixed width for
the code whose sums are reassociated (:func:`pin_256_bit_vectors`).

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
from numba import types
from numba.extending import intrinsic

MEMORY_CHECK_THRESHOLD = 2048

_llvm.set_option("ditsmc", f"-vectorize-memory-check-threshold={MEMORY_CHECK_THRESHOLD}")


# ---------------------------------------------------------------- 512-bit vectors
# LLVM's tuning for Intel cores with AVX-512 (Skylake-X onwards) prefers 256-bit vectors
# ("prefer-256-bit"), so a loop over runs does 4 doubles per instruction where 8 fit.  numba
# builds one target machine per process: NUMBA_CPU_FEATURES="<host's>,-prefer-256-bit" would
# widen every numba function in the process, the user's own included, and it moves bits of the
# n-joint law, whose sums are compiled with reassociation (45 of the 257 arrays of
# benchmarks/arm_bits.py differ, all on the Panda).  LLVM also reads the width from a function
# attribute, "prefer-vector-width" (what clang's -mprefer-vector-width sets): the paper's batch
# kernels ask for 512 bits with it, one function at a time (engine._kernel.advance and
# _plant_substep, controllers._compiled._control_phase, _fastmath.abs_pow: no fast-math in any),
# and so do the n-joint engine's lane kernel (engine._arm_kernel.advance_lanes) and every
# function of the lane ABA (arms._compiled_soa: contraction only, which the width does not
# touch).  The n-joint law's own functions are pinned at 256 bits instead (:func:`pin_256_bit_vectors`).

PREFER_512 = '"prefer-vector-width"="512"'
"""The LLVM function attribute :func:`prefer_512_bit_vectors` puts on its caller."""


def wants_512_bit(features: str) -> bool:
    """Whether a kernel compiled for a target with these LLVM features (numba's feature string,
    ``"+avx2,+avx512f,..."``) gets 512-bit vectors: the CPU has AVX-512F with 512-bit registers,
    and the user has not asked for 256 bits (``+prefer-256-bit`` in ``NUMBA_CPU_FEATURES``)."""
    f = features.split(",")
    return "+avx512f" in f and "-evex512" not in f and "+prefer-256-bit" not in f


@intrinsic
def prefer_512_bit_vectors(typingctx):
    """Compile the calling function's loops with 512-bit vectors where the CPU has AVX-512F
    (:func:`wants_512_bit` of numba's feature string); elsewhere nothing.  Call it first in the
    body of a compiled function whose loops run element-wise over runs (no fast-math
    reductions: an IEEE operation rounds each lane of an 8-wide vector as of a 4-wide one, so
    no result bit moves).  A function inlined into a caller takes the caller's width.

    The decision is made at compile time from the features numba's cache keys its entries on,
    so a cached kernel is never reused on a target that would decide otherwise.  llvmlite's
    ``FunctionAttributes`` accepts only LLVM's keyword attributes; a string attribute goes in
    through the set it is (llvmlite writes each member into the ``define`` line as it is);
    ``tests/test_wide_vectors.py`` checks that the attribute reaches LLVM and zmm registers
    come out.
    """

    def codegen(context, builder, signature, args):
        if wants_512_bit(context.codegen().magic_tuple()[2]):
            set.add(builder.function.attributes, PREFER_512)
        return context.get_dummy_value()

    return types.none(), codegen


PIN_256 = '"prefer-vector-width"="256"'
"""The LLVM function attribute :func:`pin_256_bit_vectors` puts on its caller."""


@intrinsic
def pin_256_bit_vectors(typingctx):
    """Compile the calling function's loops with at most 256-bit vectors, whatever the CPU and
    ``NUMBA_CPU_FEATURES``: for code compiled with reassociation (the n-joint law's RNEA, CRBA and
    Cholesky, ``arms._compiled._FM``, and the law's functions they may be inlined into), whose
    sums LLVM regroups by the vector width, so that their bits do not depend on the width.

    LLVM's tuning picks the width by CPU: 256 bits on Intel's AVX-512 cores ("prefer-256-bit"),
    512 on AMD's Zen 4 and Zen 5, which changed every Panda result bit between an AMD host's
    default and the same host with ``+prefer-256-bit`` (``tests/test_wide_vectors.py``).  Pinned
    at 256 the law compiles as it does on the Intel hosts and on AVX2-only ones, and the
    process-wide ``-prefer-256-bit`` no longer reaches it.  Call it first in the function's body.
    """

    def codegen(context, builder, signature, args):
        set.add(builder.function.attributes, PIN_256)
        return context.get_dummy_value()

    return types.none(), codegen


def describe_width() -> str:
    """The vector width of the paper's batch kernels in this process, in words (the benchmarks
    write it beside their numbers)."""
    from numba.core.registry import cpu_target

    features = cpu_target.target_context.codegen().magic_tuple()[2]
    if "-prefer-256-bit" in features.split(","):
        return ("512-bit vectors in every kernel but the n-joint law's, pinned at 256 "
                "(-prefer-256-bit in NUMBA_CPU_FEATURES)")
    if wants_512_bit(features):
        return "512-bit vectors in the paper's batch kernels and the n-joint lane kernel (AVX-512; prefer-vector-width=512)"
    if "+avx512f" in features.split(","):
        return "256-bit vectors (+prefer-256-bit in NUMBA_CPU_FEATURES)"
    return "LLVM's default vector width (no AVX-512)"
