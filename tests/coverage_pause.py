"""Line coverage that does not slow XLA's compiler.

On Python 3.11 coverage.py traces through a C trace function (``PyEval_SetTrace``), which
slows *every* Python frame while it is on, not only the package's; JAX's own lowering (jaxpr
to MLIR) and compile-cache code run many frames, none of them ``rmgeco``'s. So the tracer is
taken off the thread while JAX lowers and compiles a program, and put back at once: the
package's lines run only while a program is traced (still measured) or when called.

The same tracer is put back (``CTracer.start``), not a new one: it still knows the frames
that were running (a new tracer would not, and their later lines would go unrecorded). It is
per thread, so threads compiling at once each pause their own. Over ``tests/training`` and
``tests/test_latent.py`` the coverage is the same, line for line, and the tests take 0.89 of
the time (A/B over 3 pairs, 2 cores).

The two functions wrapped are JAX internals (``jax._src.interpreters.pxla``), pinned by
``constraints.txt``; if a JAX release renames them, nothing is wrapped and coverage is
measured as before, only slower.
"""

from __future__ import annotations

import functools
import sys
from collections.abc import Callable
from typing import Any

# Lowering a traced program to MLIR, and compiling it (or reading it from the cache).
_COMPILE_STEPS = ("_cached_lowering_to_hlo", "_cached_compilation")


def _is_coverage_tracer(tracer: Any) -> bool:
    return type(tracer).__name__ == "CTracer" and callable(getattr(tracer, "start", None))


def pause_coverage_while_compiling() -> None:
    """Wrap JAX's lowering and compile steps so that coverage, if on, pauses within them."""
    from jax._src.interpreters import pxla

    def paused(step: Callable[..., Any]) -> Callable[..., Any]:
        @functools.wraps(step)
        def run(*args: Any, **kwargs: Any) -> Any:
            tracer = sys.gettrace()
            if not _is_coverage_tracer(tracer):  # no coverage, another tracer, or paused
                return step(*args, **kwargs)
            sys.settrace(None)  # this thread only; the tracer itself stays started
            try:
                return step(*args, **kwargs)
            finally:
                tracer.start()  # type: ignore[union-attr]

        run.__wrapped_for_coverage__ = True  # type: ignore[attr-defined]
        return run

    for name in _COMPILE_STEPS:
        step = getattr(pxla, name, None)
        if step is not None and not getattr(step, "__wrapped_for_coverage__", False):
            setattr(pxla, name, paused(step))
