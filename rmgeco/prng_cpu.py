"""Threefry without a loop on CPU: the same random bits, several times cheaper to draw.

JAX lowers its default PRNG (threefry2x32) on CPU as a rolled ``fori_loop`` over the five
groups of four rounds, to keep compile times down; on the other platforms it is unrolled.
A loop of five tiny iterations is expensive on XLA's CPU runtime: each of the ~10 key
splits and draws of a training step became a ``while`` costing 10-20 us, about 20 % of a
GECO training step and 8 % of a plain one (``docs/agent.md``, Performance).
:func:`unroll_threefry_on_cpu` registers the unrolled lowering, the one every other platform
uses, for CPU too. It is the same function of the same inputs, so every key and every bit is
unchanged (``tests/test_prng_cpu.py`` checks this against a process without it); only the
compiled program differs.

It replaces a lowering rule of JAX's, so it needs JAX internals; when they move (a JAX
upgrade), it does nothing and says so once, and the test that the loop is gone fails.
Set ``RMGECO_ROLLED_THREEFRY=1`` to keep JAX's own lowering.
"""

from __future__ import annotations

import os
import warnings

_done = False


def unroll_threefry_on_cpu() -> bool:
    """Lower threefry2x32 on CPU without a loop, from now on in this process (idempotent).

    Returns whether the unrolled lowering is in use. Programs compiled before the call keep
    the loop."""
    global _done
    if _done:
        return True
    if os.environ.get("RMGECO_ROLLED_THREEFRY", "") not in ("", "0"):
        return False
    try:
        from jax._src.interpreters import mlir
        from jax._src.random import threefry2x32 as threefry

        rule = threefry._threefry2x32_lowering_rule  # the unrolled one (GPU, TPU)
        mlir.register_lowering(threefry.threefry2x32_p, rule, platform="cpu", inline=False)
    except (ImportError, AttributeError) as error:  # pragma: no cover - other JAX versions
        warnings.warn(
            f"rmgeco could not unroll threefry on CPU ({error}); training is slower, "
            "results are the same",
            stacklevel=2,
        )
        return False
    _done = True
    return True
