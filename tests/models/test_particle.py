"""ParticleLDS: guided particle filter against the exact Kalman filter, smoothing, particle EM."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from vid2gait import AngleSeries
from vid2gait.errors import InputShapeError, NotFittedError
from vid2gait.models import load
from vid2gait.models._kalman import kalman_filter, rts_smoother
from vid2gait.models._particle import ParticleLDS
from vid2gait.models._smc_density import InputDensity


def _system(rng: np.random.Generator, *, r: float = 0.01) -> tuple[np.ndarray, ...]:
    """A 4-state, 4-output stable system with a resonant pair, like a gait's oscillation."""
    T = np.zeros((4, 4))
    T[:2, :2] = 0.95 * np.array([[np.cos(0.3), -np.sin(0.3)], [np.sin(0.3), np.cos(0.3)]])
    T[2, 2], T[3, 3] = 0.7, -0.4
    M = rng.standard_normal((4, 4))
    A = M @ T @ np.linalg.inv(M)
    B = 0.5 * M
    C = rng.standard_normal((4, 4))
    return A, B, C, r * np.eye(4)


def _simulate(rng, A, B, C, R, n, *, laplace=False, burn=100):
    x = np.zeros(len(A))
    ys = np.empty((n + burn, len(C)))
    Lr = np.linalg.cholesky(R)
    for t in range(n + burn):
        ys[t] = C @ x + Lr @ rng.standard_normal(len(C))
        v = rng.laplace(0, 1 / np.sqrt(2), B.shape[1]) if laplace else rng.standard_normal(B.shape[1])
        x = A @ x + B @ v
    return ys[burn:]


def _stationary(A, B):
    import scipy.linalg as sla

    return sla.solve_discrete_lyapunov(A, B @ B.T)


@pytest.mark.parametrize("r", [0.01, 1e-4])
def test_loglik_matches_kalman_on_linear_gaussian(r):
    # issue 5: within +-2 nats of the exact Kalman value with 1000 particles (4 states, 200 frames).
    # r = 1e-4 is the precise-observation case where a bootstrap filter is off by ~ -170.
    errs = []
    for seed in range(4):
        rng = np.random.default_rng(seed)
        A, B, C, R = _system(rng, r=r)
        y = _simulate(rng, A, B, C, R, 200)
        P0 = _stationary(A, B)
        exact = kalman_filter(y, A, B @ B.T, C, R, np.zeros(4), P0).log_likelihood
        m = ParticleLDS.from_params(A, B, C, R, x0_cov=P0, n_particles=1000, rng=seed)
        errs.append(m.log_likelihood(y) - exact)
    assert np.max(np.abs(errs)) < 2.0, errs


def test_filtered_and_smoothed_means_match_kalman():
    rng = np.random.default_rng(7)
    A, B, C, R = _system(rng, r=0.05)
    y = _simulate(rng, A, B, C, R, 150)
    P0 = _stationary(A, B)
    kf = kalman_filter(y, A, B @ B.T, C, R, np.zeros(4), P0)
    ms, Ps, _ = rts_smoother(kf, A)
    m = ParticleLDS.from_params(A, B, C, R, x0_cov=P0, n_particles=1000, rng=1)
    res = m.filter(y)
    sd = np.sqrt(np.mean(np.diagonal(kf.covs, axis1=1, axis2=2)))
    # Monte Carlo error of a 1000-particle mean is ~ posterior sd / sqrt(ESS); 0.15 sd is loose
    assert np.sqrt(np.mean((res.means - kf.means) ** 2)) < 0.15 * sd
    sm = m.smooth(y, n_trajectories=40)
    sds = np.sqrt(np.mean(np.diagonal(Ps, axis1=1, axis2=2)))
    # 40 backward trajectories: sd/sqrt(40) ~ 0.16 sd per entry, plus path degeneracy; allow 0.3 sd
    assert np.sqrt(np.mean((sm.means - ms) ** 2)) < 0.3 * sds
    assert sm.trajectories.shape == (40, 150, 4)


def test_laplace_model_preferred_on_laplace_data():
    # the exact-density weights: on Laplace-input data with precise outputs the Laplace model must
    # win by a clear margin (the Gaussian model is wrong in every step), and two runs must agree
    rng = np.random.default_rng(3)
    A, B, C, R = _system(rng, r=1e-3)
    y = _simulate(rng, A, B, C, R, 200, laplace=True)
    P0 = _stationary(A, B)
    lap = ParticleLDS.from_params(A, B, C, R, density="laplace", x0_cov=P0, rng=0)
    gau = ParticleLDS.from_params(A, B, C, R, density="gaussian", x0_cov=P0, rng=0)
    l1, l2 = lap.log_likelihood(y), lap.log_likelihood(y, rng=99)
    assert abs(l1 - l2) < 3.0  # Monte Carlo sd of the estimate is ~1 nat here
    assert l1 > gau.log_likelihood(y) + 10.0


def _eig_err(a, b):
    la, lb = np.linalg.eigvals(a), np.linalg.eigvals(b)
    d = np.abs(la[:, None] - lb[None])
    r, c = linear_sum_assignment(d)
    return float(d[r, c].mean())


def _kl_laplace(density: InputDensity) -> float:
    """Mean over components of KL(unit Laplace || fitted component), best sign, on a grid (nats)."""
    x = np.linspace(-10, 10, 4001)
    dx = x[1] - x[0]
    b = 1 / np.sqrt(2)
    lp = -np.abs(x) / b - np.log(2 * b)
    out = []
    for i in range(density.n_inputs):
        best = np.inf
        for sgn in (1.0, -1.0):
            v = np.zeros((len(x), density.n_inputs))
            v[:, i] = sgn * x
            lq = density.logpdf_each(v)[:, i]
            best = min(best, float(np.sum(np.exp(lp) * (lp - lq)) * dx))
        out.append(best)
    return float(np.mean(out))


def test_particle_em_recovers_laplace_system():
    rng = np.random.default_rng(2)
    A, B, C, R = _system(rng, r=0.05)
    y = _simulate(rng, A, B, C, R, 300, laplace=True)
    s = AngleSeries(y, fps=30, joint_names=[f"j{i}" for i in range(4)])
    m = ParticleLDS(4, density="mixture", n_particles=300, n_em_iter=5, n_smooth=6, rng=0).fit(s)
    g = m.gaussian_params_
    e_part, e_gauss = _eig_err(m.A_, A), _eig_err(g["A"], A)
    # measured 0.028 vs 0.041 on this seed; both must be small, the particle one no worse (+0.01 MC)
    assert e_part < 0.06
    assert e_part <= e_gauss + 0.01
    # Gaussian input density: KL(Laplace || N(0, 1)) = 0.072 nats per component
    assert _kl_laplace(m.density_) < 0.072
    assert m.score(s)["stable"]


def test_save_load_round_trip(tmp_path):
    rng = np.random.default_rng(5)
    A, B, C, R = _system(rng)
    y = _simulate(rng, A, B, C, R, 60, laplace=True)
    m = ParticleLDS.from_params(A, B, C, R, density="laplace", n_particles=200, rng=0)
    m.save(tmp_path / "pm")
    m2 = load(tmp_path / "pm")
    assert isinstance(m2, ParticleLDS)
    assert m2.log_likelihood(y, rng=4) == pytest.approx(m.log_likelihood(y, rng=4), abs=1e-9)
    sim1, sim2 = m.simulate(30, rng=1), m2.simulate(30, rng=1)
    np.testing.assert_allclose(sim1.values, sim2.values)


def test_mixture_and_histogram_densities_round_trip(tmp_path):
    rng = np.random.default_rng(0)
    v = rng.laplace(0, 1 / np.sqrt(2), (500, 2))
    for kind in ("mixture", "histogram"):
        dens = InputDensity.fit(kind, v)
        # the Gaussian-mixture proposal approximates the density: KL(Laplace || density) small
        assert _kl_laplace(dens) < 0.1
        m = ParticleLDS.from_params(np.eye(2) * 0.5, np.eye(2), np.eye(2), np.eye(2) * 0.1,
                                    density=dens, n_particles=100)
        m.save(tmp_path / kind)
        m2 = load(tmp_path / kind)
        np.testing.assert_allclose(m2.density_.logpdf(v[:5]), dens.logpdf(v[:5]))


def test_errors():
    with pytest.raises(NotFittedError, match="not fitted"):
        ParticleLDS().simulate(5)
    with pytest.raises(InputShapeError, match=r"got A \(2, 2\), B \(3, 1\)"):
        ParticleLDS.from_params(np.eye(2), np.ones((3, 1)), np.eye(2), np.eye(2))
    with pytest.raises(ValueError, match="R must be positive definite"):
        ParticleLDS.from_params(np.eye(2), np.eye(2), np.eye(2), np.diag([1.0, -1.0]))
    with pytest.raises(ValueError, match="density must be one of"):
        ParticleLDS(density="cauchy").fit(AngleSeries(np.random.default_rng(0).normal(size=(80, 2)),
                                                      fps=30, joint_names=["a", "b"]))
    with pytest.raises(ValueError, match="m_step must be 'deconv' or 'ica'; got 'em'"):
        ParticleLDS(m_step="em").fit(AngleSeries(np.random.default_rng(0).normal(size=(80, 2)),
                                                 fps=30, joint_names=["a", "b"]))
    with pytest.raises(ValueError, match="needs at least 32 frames; got 20"):
        ParticleLDS(2).fit(AngleSeries(np.random.default_rng(0).normal(size=(20, 2)), fps=30,
                                       joint_names=["a", "b"]))
    m = ParticleLDS.from_params(np.eye(2) * 0.5, np.ones((2, 1)), np.eye(2), np.eye(2))
    with pytest.raises(ValueError, match=r"square invertible B; got B of shape \(2, 1\)"):
        m.smooth(np.zeros((5, 2)))


def test_predict_score_and_model_kinds():
    from vid2gait.models import MODEL_KINDS, make_model

    assert {"dynica", "particle"} <= set(MODEL_KINDS)
    rng = np.random.default_rng(8)
    A, B, C, R = _system(rng, r=0.01)
    y = _simulate(rng, A, B, C, R, 120, laplace=True)
    s = AngleSeries(y, fps=30, joint_names=NAMES4)
    m = make_model("particle", order=4, n_particles=200, n_em_iter=2, n_smooth=4,
                   max_range_ratio=None).fit(s, rng=0)  # a known system, not a gait: no range bound
    assert isinstance(m, ParticleLDS) and m.A_.shape == (4, 4)
    sc = m.score(s, rng=1)
    assert set(sc) >= {"residual_rms_deg", "kl", "prediction_rms_deg", "log_likelihood", "stable"}
    # one-step prediction error is below the output's own spread (a model that predicts at all)
    assert sc["residual_rms_deg"] < np.degrees(y.std())
    assert sc["prediction_rms_deg"][1] == pytest.approx(sc["residual_rms_deg"], rel=0.05)
    p5 = m.predict(s, k=5, rng=1)
    assert np.isnan(p5[:5]).all() and np.isfinite(p5[5:]).all()
    assert m.simulate(50, rng=0).n_frames == 50


NAMES4 = ["j0", "j1", "j2", "j3"]


def test_deconv_m_step_runs_and_keeps_unit_variance_sources():
    rng = np.random.default_rng(9)
    A, B, C, R = _system(rng, r=0.02)
    y = _simulate(rng, A, B, C, R, 150, laplace=True)
    s = AngleSeries(y, fps=30, joint_names=NAMES4)
    m = ParticleLDS(4, n_particles=150, n_em_iter=1, n_smooth=4, m_step="deconv", rng=0).fit(s)
    np.testing.assert_allclose(m.sources_.std(axis=0), 1.0, atol=1e-9)
    assert m.score(s, rng=0)["stable"]
    # the eigenvalues still land near the truth (one step of EM on 150 frames: loose 0.25)
    assert _eig_err(m.A_, A) < 0.25


def test_collapsed_gaussian_proposal_targets_the_same_likelihood():
    # with many inputs the proposal falls back to one moment-matched Gaussian per input; the exact
    # density ratio in the weights keeps the target, so both proposals estimate the same log p(y)
    from vid2gait.models._smc import particle_filter, proposal_mixture

    rng = np.random.default_rng(6)
    A, B, C, R = _system(rng, r=1e-3)
    y = _simulate(rng, A, B, C, R, 150, laplace=True)
    dens = InputDensity("laplace", 4)
    assert proposal_mixture(dens, max_table=1)[0].shape == (4, 1)
    P0 = _stationary(A, B)
    args = (y, A, B, C, R, np.zeros(4), P0, dens)
    full = particle_filter(*args, n_particles=1000, rng=np.random.default_rng(0))
    coll = particle_filter(*args, n_particles=1000, rng=np.random.default_rng(0), max_table=1)
    # Monte Carlo sd of each estimate ~1 nat (measured); 4 nats is a 3-sigma band on the difference
    assert abs(full.log_likelihood - coll.log_likelihood) < 4.0
