"""Tests of the oracle 2D navigation experiment (App. C.2)."""

import json
import math

import numpy as np
import pytest

from sb3_skewfit.oracle import OracleConfig, run_alphas, run_oracle
from sb3_skewfit.skew import truncate_weights
from sb3_skewfit.zoo import cli
from sb3_skewfit.zoo.oracle_command import main, parse_args

# The smallest budget found to separate alpha = -1 from alpha = 0 with the default uniform_fraction
# 0.5 (last buffer entropy: margins 0.057 / 0.089 on seeds 0 / 1; mean goal entropy over the last 4
# iterations: 0.10 / 0.12; at 8 iterations seed 0 does not separate yet). App. C.2 uses 1000 goals
# and 1000 batches of 256.
SMALL_BUDGET = dict(iterations=12, goals_per_iteration=250, vae_batches=100, batch_size=128, init_batches=200)


def small_config(**kwargs) -> OracleConfig:
    return OracleConfig(**{**SMALL_BUDGET, "verbose": False, **kwargs})


@pytest.fixture(scope="module")
def alpha_comparison():
    return run_alphas(small_config(seed=0), [-1.0, 0.0])


def test_skew_fit_explores_more_than_mle(alpha_comparison):
    skew, mle = alpha_comparison["runs"]
    assert skew["config"]["alpha"] == -1.0 and mle["config"]["alpha"] == 0.0

    def late_goal_entropy(run):
        return np.mean([r["entropy_goals"] for r in run["iterations"][-4:]])

    assert skew["iterations"][-1]["entropy_buffer"] > mle["iterations"][-1]["entropy_buffer"] + 0.03
    assert late_goal_entropy(skew) > late_goal_entropy(mle) + 0.05
    # alpha = 0 is maximum likelihood: uniform SIR, full ESS, the model stays near the start.
    assert all(r["ess_fraction"] == pytest.approx(1.0) for r in mle["iterations"])
    assert all(r["ess_fraction"] < 1.0 for r in skew["iterations"])


def test_results_are_complete_and_normalised(alpha_comparison):
    run = alpha_comparison["runs"][0]
    assert run["valid_cells"] == 400 and run["max_entropy_nats"] == pytest.approx(math.log(400))
    assert run["max_entropy"] == 1.0
    assert len(run["iterations"]) == SMALL_BUDGET["iterations"]
    sizes = [r["buffer_size"] for r in run["iterations"]]
    assert sizes == [1000 + 250 * (i + 1) for i in range(SMALL_BUDGET["iterations"])]
    for r in run["iterations"]:
        for key in ("entropy_goals", "entropy_states", "entropy_buffer", "entropy_skewed", "ess_fraction"):
            assert 0.0 <= r[key] <= 1.0, (key, r[key])
        for key in ("vae_loss", "vae_recon", "vae_kl", "seconds"):
            assert math.isfinite(r[key])
    heatmaps = run["final_heatmaps"]
    assert np.asarray(heatmaps["buffer"]).sum() == sizes[-1]
    assert np.asarray(heatmaps["goals"]).sum() == SMALL_BUDGET["goals_per_iteration"]
    json.dumps(alpha_comparison)  # plain data only


def test_same_seed_same_results():
    config = small_config(iterations=2, vae_batches=5, init_batches=5, goals_per_iteration=50)
    a, b = run_oracle(config), run_oracle(config)
    for ra, rb in zip(a["iterations"], b["iterations"], strict=False):
        assert ra["entropy_goals"] == rb["entropy_goals"] and ra["vae_loss"] == rb["vae_loss"]


def test_buffer_capacity_keeps_the_most_recent_states():
    run = run_oracle(small_config(iterations=3, vae_batches=2, init_batches=2, goals_per_iteration=400, buffer_capacity=1200))
    assert [r["buffer_size"] for r in run["iterations"]] == [1200, 1200, 1200]


def test_truncate_weights():
    w = np.array([0.7, 0.1, 0.1, 0.1])
    assert truncate_weights(w, None) is w
    # At most 2 / 4 of the mass on one state after renormalising; the order is kept.
    np.testing.assert_allclose(truncate_weights(w, 2.0), [0.5, 1 / 6, 1 / 6, 1 / 6])
    np.testing.assert_allclose(truncate_weights(w, 1.0), np.full(4, 0.25))
    assert truncate_weights(w, 3.0) is w  # 4 * 0.7 <= 3: nothing to truncate
    rng = np.random.default_rng(0)
    heavy = np.exp(rng.normal(0.0, 5.0, 5000))
    heavy /= heavy.sum()
    for ratio in (1.5, 10.0, 100.0):
        out = truncate_weights(heavy, ratio)
        assert out.sum() == pytest.approx(1.0)
        assert out.max() * out.size == pytest.approx(ratio)
        assert np.all(np.diff(out[np.argsort(heavy)]) >= -1e-15)
    run = run_oracle(small_config(iterations=2, vae_batches=5, init_batches=5, goals_per_iteration=50, max_weight_ratio=3.0))
    assert all(r["max_weight_ratio_observed"] <= 3.0 + 1e-9 for r in run["iterations"])


def test_truncated_skew_weights_are_exact_where_the_weights_underflow():
    """``skew_weights(log_q, alpha, r)`` truncates the log weights: a p_skewed whose weights span
    more than float64's range (a barely trained VAE: log q from -7600 to 0) is capped exactly, where
    truncating the underflowed weights would divide 0 by 0."""
    from sb3_skewfit.skew import skew_weights

    log_q = -400.0 * np.arange(20)  # each state e^400 times rarer than the one before
    w = skew_weights(log_q, -1.0, 4.0)  # at most 4 / 20 of the mass on one state
    # k = n / r - 1 = 4 rarest states capped at the 5th's weight: five at 0.2, the rest e^-400 and below.
    np.testing.assert_allclose(w[-5:], 0.2)
    assert w.sum() == pytest.approx(1.0) and w[:-5].max() < 1e-150
    assert np.all(np.diff(w) >= 0)  # the order of the skew is kept
    # Where the weights do not underflow, the same as truncating the weights.
    rng = np.random.default_rng(1)
    moderate = rng.normal(0.0, 3.0, 3000)
    for ratio in (1.0, 2.0, 10.0, 100.0):
        np.testing.assert_allclose(
            skew_weights(moderate, -1.0, ratio), truncate_weights(skew_weights(moderate, -1.0), ratio), rtol=1e-9, atol=1e-300
        )
    # Weights that are 0 (no estimate): fewer than n / r non-zero ones cannot reach the cap, so uniform over them.
    np.testing.assert_allclose(truncate_weights(np.array([0.9, 0.1, 0.0, 0.0, 0.0, 0.0]), 2.0), [0.5, 0.5, 0, 0, 0, 0])
    np.testing.assert_allclose(skew_weights(np.array([-5.0, -1.0, np.nan, np.nan]), -1.0, 1.0), [0.5, 0.5, 0, 0])


def test_cli_writes_json_and_png(tmp_path):
    out, png = tmp_path / "out.json", tmp_path / "out.png"
    main(
        [
            "--alpha",
            "-1",
            "--compare",
            "0",
            "--iterations",
            "2",
            "--goals-per-iteration",
            "50",
            "--vae-batches",
            "5",
            "--init-batches",
            "5",
            "--batch-size",
            "32",
            "--seed",
            "3",
            "--output",
            str(out),
            "--png",
            str(png),
            "--quiet",
        ]
    )
    results = json.loads(out.read_text())
    assert [r["config"]["alpha"] for r in results["runs"]] == [-1.0, 0.0]
    assert all(r["config"]["seed"] == 3 and r["config"]["vae_batches"] == 5 for r in results["runs"])
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    "argv, flag",
    [
        (["--alpha", "0.5"], "--alpha"),
        (["--alpha", "nan"], "--alpha"),
        (["--alpha", "-1", "--compare", "2"], "--alpha"),
        (["--env", "SkewFit/FourRoom-v0"], "--env"),
        (["--env", "CartPole-v1"], "--env"),
        (["--iterations", "0"], "--iterations"),
        (["--max-weight-ratio", "0.5"], "--max-weight-ratio"),
    ],
)
def test_bad_input_is_a_one_line_value_error(argv, flag):
    with pytest.raises(ValueError) as info:
        parse_args(argv)
    message = str(info.value)
    assert message.startswith(flag) and "\n" not in message
    assert argv[argv.index(flag) + 1] in message or flag == "--alpha"


def test_bad_config_values():
    with pytest.raises(ValueError, match="alpha must be a number <= 0"):
        OracleConfig(alpha=1.0)
    with pytest.raises(ValueError, match="supports"):
        OracleConfig(env_id="Nope-v0")
    with pytest.raises(ValueError, match="--iterations"):
        OracleConfig(iterations=0)
    for fraction in (-0.1, 1.5, "half", True):
        with pytest.raises(ValueError, match="--uniform-fraction"):
            OracleConfig(uniform_fraction=fraction)


def test_uniform_fraction_mixes_the_vae_batches(monkeypatch):
    """Each VAE batch of a skewed iteration holds round(fraction * batch) uniform draws, the rest from SIR."""
    from sb3_skewfit import oracle

    drawn = []
    real = oracle.SIRSampler.sample
    monkeypatch.setattr(oracle.SIRSampler, "sample", lambda self, n, rng: drawn.append(n) or real(self, n, rng))
    small = dict(iterations=1, goals_per_iteration=50, vae_batches=4, init_batches=2, batch_size=32, verbose=False)
    run_oracle(OracleConfig(alpha=-1.0, uniform_fraction=0.25, **small))
    assert drawn[0] == 4 * 24  # the training draws (the next one is the entropy of p_skewed)
    drawn.clear()
    run_oracle(OracleConfig(alpha=-1.0, uniform_fraction=0.0, **small))
    assert drawn[0] == 4 * 32  # C.2: p_skewed alone


def test_cli_reports_bad_alpha_in_one_line_and_exits_2(capsys):
    with pytest.raises(SystemExit) as info:
        cli.main(["oracle", "--alpha", "1", "--iterations", "1"])
    assert info.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--alpha" in err and "<= 0" in err


def test_oracle_takes_a_layout(tmp_path):
    out = tmp_path / "serpentine.json"
    main(
        [
            "--iterations",
            "1",
            "--goals-per-iteration",
            "50",
            "--vae-batches",
            "5",
            "--init-batches",
            "5",
            "--batch-size",
            "32",
            "--env-kwargs",
            "walls:serpentine",
            "--output",
            str(out),
            "--quiet",
        ]
    )
    run = json.loads(out.read_text())["runs"][0]
    from sb3_skewfit.envs.walls import serpentine_walls

    np.testing.assert_allclose(run["walls"], serpentine_walls())
    assert run["config"]["env_kwargs"] == {"walls": "serpentine"}
    config, *_ = parse_args(["--env-kwargs", "walls:u_shape", "noise_std:0.1"])
    assert config.env_kwargs == {"walls": "u_shape", "noise_std": 0.1}
    with pytest.raises(ValueError, match="KEY:VALUE"):
        parse_args(["--env-kwargs", "walls"])
