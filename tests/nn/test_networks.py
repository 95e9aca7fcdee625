"""Q-network shapes, the paper's layer sizes, dueling identity and the encoder seam."""

from __future__ import annotations

import flax.linen as nn
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from rmgeco.nn.networks import (
    CNNEncoder,
    IndexedEncoder,
    MixedEncoder,
    MLPEncoder,
    OneHotEncoder,
    PerStateQNetwork,
    QNetwork,
    check_encoder_fits,
    make_encoder,
)

KEY = jax.random.key(0)


def _init_and_apply(module, *args, **kwargs):
    """Parameters and output of ``module`` on ``args``, in one compiled call (fast tests)."""

    def run(*args):
        params = module.init(KEY, *args)
        return params, module.apply(params, *args, **kwargs)

    return jax.jit(run)(*args)


def _kernel_shapes(params, module: str) -> list[tuple[int, ...]]:
    layers = params["params"][module] if module else params["params"]
    names = sorted(name for name in layers if name.startswith("Dense_"))
    return [tuple(layers[name]["kernel"].shape) for name in names]


def test_paper_network_layer_sizes_with_as_and_geco():
    # Grid Navigation 4x4: 6 observation values, 18 RM states (AS one-hot), 32-d GNN, 8 actions.
    network = QNetwork(num_actions=8, encoder=MLPEncoder())
    obs, abstract, embedding = jnp.zeros((5, 6), jnp.int32), jnp.zeros((5, 18)), jnp.zeros((5, 32))
    params, q = _init_and_apply(network, obs, abstract, embedding)
    assert _kernel_shapes(params, "encoder") == [(6, 32), (32, 32), (32, 32)]
    assert _kernel_shapes(params, "") == [(32 + 18 + 32, 64), (64, 64), (64, 8)]
    assert q.shape == (5, 8)


@pytest.mark.parametrize(("with_as", "with_embedding", "width"), [
    (False, False, 32), (True, False, 32 + 3), (False, True, 32 + 4), (True, True, 32 + 7),
])  # fmt: skip
def test_mlp_network_shapes_with_and_without_context(with_as, with_embedding, width):
    network = QNetwork(num_actions=6, encoder=MLPEncoder())
    obs = jnp.ones((2, 7, 6))  # two leading batch axes
    abstract = jnp.ones((2, 7, 3)) if with_as else None
    embedding = jnp.ones((2, 7, 4)) if with_embedding else None
    params, q = _init_and_apply(network, obs, abstract, embedding)
    assert _kernel_shapes(params, "")[0] == (width, 64)
    assert q.shape == (2, 7, 6) and q.dtype == jnp.float32
    single = network.apply(
        params, obs[0, 0], *(x if x is None else x[0, 0] for x in (abstract, embedding))
    )
    np.testing.assert_allclose(single, q[0, 0], rtol=1e-5, atol=1e-6)


def test_cnn_network_on_uint8_images_batched_and_single():
    image = jax.random.randint(KEY, (3, 16, 16, 3), 0, 256).astype(jnp.uint8)
    network = QNetwork(num_actions=5, encoder=CNNEncoder(), hidden=(16,))
    params, q = _init_and_apply(network, image, None, jnp.zeros((3, 2)))
    assert q.shape == (3, 5)
    conv = params["params"]["encoder"]["Conv_1"]["kernel"]
    assert conv.shape == (3, 3, 16, 32)  # two stride-2 convolutions: 16x16 -> 8x8 -> 4x4
    assert params["params"]["encoder"]["Dense_0"]["kernel"].shape == (4 * 4 * 32, 32)
    single = jax.jit(network.apply)(params, image[1], None, jnp.zeros(2))
    np.testing.assert_allclose(single, q[1], rtol=1e-5, atol=1e-6)


def test_cnn_scales_pixels_to_unit_interval():
    encoder = CNNEncoder(channels=(1,), kernel_size=1, stride=1, features=1)
    params = encoder.init(KEY, jnp.zeros((1, 1, 3), jnp.uint8))
    params = jax.tree.map(jnp.ones_like, params)  # weights 1, biases 1
    # one pixel of (255, 0, 51): conv = 1 + 1 + 0 + 0.2 = 2.2, relu, dense = 2.2 + 1
    out = encoder.apply(params, jnp.array([[[255, 0, 51]]], jnp.uint8))
    np.testing.assert_allclose(out, [3.2], rtol=1e-6)


def test_mixed_encoder_joins_both_feature_sets():
    obs = {"symbolic": jnp.ones((4, 6), jnp.int32), "image": jnp.zeros((4, 16, 16, 3), jnp.uint8)}
    encoder = make_encoder("mixed", (32, 24))
    assert isinstance(encoder, MixedEncoder)
    network = QNetwork(num_actions=3, encoder=encoder)
    params, q = _init_and_apply(network, obs, jnp.ones((4, 2)))
    assert _kernel_shapes(params, "")[0] == (24 + 24 + 2, 64)  # MLP 24 ++ CNN 24 ++ AS 2
    assert q.shape == (4, 3)


def test_make_encoder_rejects_unknown_kind_naming_allowed():
    with pytest.raises(ValueError, match="cnn, mixed, mlp"):
        make_encoder("transformer")


def test_onehot_encoder_is_the_mlp_over_each_entrys_one_hot():
    obs = jnp.array([[0, 2], [3, 1], [1, 0]], jnp.int32)  # (row, col) cells of a 4 x 3 grid
    encoder = make_encoder("onehot", (5, 2), sizes=(4, 3))
    assert isinstance(encoder, OneHotEncoder)
    params, out = _init_and_apply(encoder, obs)
    inner = {"params": params["params"]["MLPEncoder_0"]}  # the MLP over the one-hots
    assert _kernel_shapes(inner, "") == [(4 + 3, 5), (5, 2)]
    by_hand = np.array([[1, 0, 0, 0, 0, 0, 1], [0, 0, 0, 1, 0, 1, 0], [0, 1, 0, 0, 1, 0, 0]],
                       np.float32)  # fmt: skip
    expected = MLPEncoder(hidden=(5, 2)).apply(inner, jnp.asarray(by_hand))
    np.testing.assert_allclose(out, expected, rtol=1e-6)
    with pytest.raises(ValueError, match="declares none \\(no `observation_sizes`\\)"):
        make_encoder("onehot", (5, 2))


def test_dueling_head_mean_q_equals_value():
    network = QNetwork(num_actions=4, encoder=MLPEncoder(), dueling=True)
    obs = jax.random.normal(KEY, (10, 6))
    params, (q, state) = _init_and_apply(network, obs, capture_intermediates=True)
    assert {"value", "advantage"} <= set(params["params"])
    value = state["intermediates"]["value"]["__call__"][0]
    assert q.shape == (10, 4) and value.shape == (10, 1)
    np.testing.assert_allclose(q.mean(axis=-1, keepdims=True), value, atol=1e-5)


def test_user_encoder_plugs_into_the_seam():
    class Doubler(nn.Module):
        @nn.compact
        def __call__(self, obs):
            return nn.Dense(3, use_bias=False, name="proj")(obs * 2.0)

    network = QNetwork(num_actions=2, encoder=Doubler())
    params, q = _init_and_apply(network, jnp.ones((1, 5)))
    assert params["params"]["encoder"]["proj"]["kernel"].shape == (5, 3)
    assert q.shape == (1, 2)


def test_mlp_encoder_has_no_final_relu_by_default():
    encoder = MLPEncoder(hidden=(2,))
    params = jax.tree.map(lambda p: -jnp.ones_like(p), encoder.init(KEY, jnp.zeros(1)))
    np.testing.assert_allclose(encoder.apply(params, jnp.ones(1)), [-2.0, -2.0])
    relu_encoder = MLPEncoder(hidden=(2,), activate_final=True)
    np.testing.assert_allclose(relu_encoder.apply(params, jnp.ones(1)), [0.0, 0.0])


def test_an_encoder_is_checked_against_the_observation_it_would_read():
    vector = jax.ShapeDtypeStruct((6,), jnp.int32)
    image = jax.ShapeDtypeStruct((32, 32, 3), jnp.uint8)
    mixed = {"symbolic": vector, "image": image}
    for kind, fits in (("mlp", vector), ("cnn", image), ("mixed", mixed)):
        check_encoder_fits(kind, fits, kind)  # each reads its own
    with pytest.raises(ValueError, match=r"^--algo.encoder cnn reads a uint8 image \[H, W, C\], "
                       r"and this task's observation is int32\[6\]; encoders that read it: "
                       r"mlp, onehot$"):  # fmt: skip
        check_encoder_fits("cnn", vector, "--algo.encoder cnn")
    with pytest.raises(ValueError, match=r"observation is \{'image': uint8\[32, 32, 3\], "
                       r"'symbolic': int32\[6\]\}; encoders that read it: mixed$"):  # fmt: skip
        check_encoder_fits("mlp", mixed, "mlp")
    with pytest.raises(ValueError, match=r"float32\[32, 32, 3\]; encoders that read it: none "
                       "of mlp, onehot, cnn, mixed"):  # fmt: skip
        check_encoder_fits("cnn", jax.ShapeDtypeStruct((32, 32, 3), jnp.float32), "cnn")


def test_per_state_networks_run_each_samples_own_slot() -> None:
    network = PerStateQNetwork(num_actions=3, num_slots=4, hidden=(5,))
    obs = jax.random.normal(KEY, (6, 2))
    slots = jnp.array([0, 3, 3, 1, 2, 0])
    params, q = _init_and_apply(network, obs, jax.nn.one_hot(slots, 4))
    layers = params["params"]
    assert layers["kernel_0"].shape == (4, 2, 5) and layers["kernel_1"].shape == (4, 5, 3)
    for i, slot in enumerate(np.asarray(slots)):
        hidden = np.maximum(np.asarray(obs[i]) @ np.asarray(layers["kernel_0"][slot])
                            + np.asarray(layers["bias_0"][slot]), 0)  # fmt: skip
        expected = hidden @ np.asarray(layers["kernel_1"][slot]) + np.asarray(
            layers["bias_1"][slot]
        )
        np.testing.assert_allclose(np.asarray(q[i]), expected, rtol=1e-5, atol=1e-6)
    # Slots learn apart: a slot's kernels differ (drawn each on its own), so do their values.
    assert not np.allclose(np.asarray(layers["kernel_0"][0]), np.asarray(layers["kernel_0"][1]))
    with pytest.raises(ValueError, match="read their slot from the abstract state"):
        network.init(KEY, obs)


def test_an_indexed_encoder_is_the_dense_layer_of_the_observation_with_the_index_one_hot() -> None:
    encoder = IndexedEncoder(features=4, num_indices=5)
    obs, index = jnp.asarray([[0.5, -1.0, 2.0], [1.0, 0.0, -0.5]]), jnp.asarray([3, 0])
    params = encoder.init(jax.random.key(0), (obs, index))["params"]
    # The same layer written as one Dense over [obs, one_hot(index)]
    kernel = jnp.concatenate([params["Dense_0"]["kernel"], params["Embed_0"]["embedding"]])
    joined = jnp.concatenate([obs, jax.nn.one_hot(index, 5)], -1)
    want = jax.nn.relu(joined @ kernel + params["Dense_0"]["bias"])
    np.testing.assert_allclose(encoder.apply({"params": params}, (obs, index)), want, rtol=1e-6)
