"""The unrolled threefry lowering on CPU: no loop left, and the very same random bits."""

import json
import os
import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np

from rmgeco.prng_cpu import unroll_threefry_on_cpu

# Keys, splits, fold-ins and draws of several shapes: what a training step uses.
DRAWS = """
import jax, json
key = jax.random.key(7)
a, b = jax.random.split(key)
out = {
    "bits": jax.random.bits(jax.random.fold_in(a, 3), (5,)).tolist(),
    "split": jax.random.key_data(jax.random.split(b, 3)).tolist(),
    "uniform": jax.random.uniform(a, (2, 3)).tolist(),
    "randint": jax.random.randint(b, (4,), 0, 100).tolist(),
    "jit_vmap": jax.jit(jax.vmap(lambda k: jax.random.normal(k, (2,))))(
        jax.random.split(key, 3)).tolist(),
}
print(json.dumps(out))
"""


def _draws_in_subprocess(prelude: str, env: dict[str, str] | None = None) -> dict:
    done = subprocess.run(
        [sys.executable, "-c", prelude + DRAWS], capture_output=True, text=True, check=True,
        env={**os.environ, "JAX_PLATFORMS": "cpu", **(env or {})},
    )  # fmt: skip
    return json.loads(done.stdout.strip().splitlines()[-1])


LOOP_CHECK = """
import jax
def draws(key):
    a, b = jax.random.split(key)
    return jax.random.uniform(a, (3,)), jax.random.randint(b, (), 0, 9)
hlo = jax.jit(draws).lower(jax.random.key(0)).compile().as_text()
print(" while(" in hlo)
"""


def _has_loop(prelude: str) -> bool:
    done = subprocess.run(
        [sys.executable, "-c", prelude + LOOP_CHECK], capture_output=True, text=True,
        check=True, env={**os.environ, "JAX_PLATFORMS": "cpu"},
    )  # fmt: skip
    return done.stdout.strip().splitlines()[-1] == "True"


def test_split_and_draws_have_no_loop_after_unrolling():
    assert _has_loop("")  # JAX's own CPU lowering: a rolled loop (what this module removes)
    assert not _has_loop("from rmgeco.prng_cpu import unroll_threefry_on_cpu\n"
                         "assert unroll_threefry_on_cpu()\n")  # fmt: skip


def test_unrolled_bits_equal_jax_own_rolled_ones():
    rolled = _draws_in_subprocess("")
    unrolled = _draws_in_subprocess(
        "from rmgeco.prng_cpu import unroll_threefry_on_cpu\nassert unroll_threefry_on_cpu()\n"
    )
    assert unrolled == rolled
    # And this process (unrolled by the test above or by any Trainer) agrees too.
    assert unroll_threefry_on_cpu()
    key = jax.random.key(7)
    a, _ = jax.random.split(key)
    np.testing.assert_array_equal(
        jax.random.bits(jax.random.fold_in(a, 3), (5,)), jnp.asarray(rolled["bits"], jnp.uint32)
    )


def test_opting_out_keeps_jax_lowering():
    out = subprocess.run(
        [sys.executable, "-c",
         "from rmgeco.prng_cpu import unroll_threefry_on_cpu; print(unroll_threefry_on_cpu())"],
        capture_output=True, text=True, check=True,
        env={**os.environ, "RMGECO_ROLLED_THREEFRY": "1"},
    )  # fmt: skip
    assert out.stdout.strip() == "False"
