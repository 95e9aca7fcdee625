"""A persistent XLA compilation cache for the long-running commands.

A transfer study compiles its training chunk, evaluator and init programs once per run
(5-15 s each on a 2-core CPU); with the cache, a rerun or a resumed study loads them from disk
(a fig3-quick source run: about 29 s cold, 9 s warm). The folder is ``$RMGECO_XLA_CACHE``, or
``~/.cache/rmgeco/xla``; ``RMGECO_XLA_CACHE=off`` turns the cache off. Benchmarks do not use
it, so the compile seconds they report are real.
"""

from __future__ import annotations

import os
from pathlib import Path

import jax


def enable_compile_cache() -> Path | None:
    """Point JAX's persistent cache at the folder (every program, however quick to compile);
    returns the folder, or None when turned off."""
    setting = os.environ.get("RMGECO_XLA_CACHE", "")
    if setting.lower() == "off":
        return None
    folder = Path(setting) if setting else Path.home() / ".cache" / "rmgeco" / "xla"
    folder.mkdir(parents=True, exist_ok=True)
    jax.config.update("jax_compilation_cache_dir", str(folder))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
    return folder
