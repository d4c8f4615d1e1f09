"""Levenberg-Marquardt with the autodiff Jacobian: the second-order finish of a fit.

Adam (:mod:`shadelab.fit.optimize`) finds the basin cheaply; near a minimum of a
least-squares loss its first-order steps crawl, where a damped Gauss-Newton step
converges quadratically. The Jacobian J of the residuals r comes exact from Dr.Jit's
forward-mode autodiff, one tangent per parameter, all P columns traced into one kernel;
scipy's ``least_squares`` (the baseline) estimates it by finite differences, P + 1
residual evaluations per iteration, each good to only about sqrt(float32 eps).

Written here rather than handing J to ``scipy.optimize.least_squares(jac=...)``: scipy's
solvers factor the 3N x P Jacobian itself (QR or SVD, float64, O(N P^2) per iteration,
2.4 GB for J at 10^6 samples and 3 lobes), while a damped Gauss-Newton step needs only the
P x P normal equations J^T J h = -J^T r, accumulated here chunk by chunk (float32 products,
float64 sums); and scipy stays a dependency of the baseline alone.

Damping: Marquardt's scaling mu diag(J^T J), and Nielsen's update of mu from the gain ratio
(Madsen, Nielsen & Tingleff 2004, "Methods for non-linear least squares problems", Alg. 3.16).
"""
from __future__ import annotations

import drjit as dr
import numpy as np

# Samples per Jacobian kernel: 3 x 2^17 rows x P columns of float32 stay below 70 MB at
# P = 42 (3 Lafortune lobes), whatever the number of samples.
CHUNK = 1 << 17
# Forward passes that keep the graph's edges, so that the next parameter's tangent can be
# propagated through the same traced residuals.
KEEP_GRAPH = dr.ADFlag.ClearInterior | dr.ADFlag.ClearInput
# Initial damping relative to the largest diagonal entry of J^T J (Madsen et al.: 1e-6 for
# a good start, 1e-3 for a poor one; Adam hands over a good one).
TAU = 1e-6
# Consecutive rejected steps after which the loss cannot improve at float32 resolution.
MAX_REJECTIONS = 10


def normal_equations(objective, theta):
    """(J^T J, J^T r, loss) at ``theta``, scaled so that loss = |r|^2 / (3 N) = objective.value.

    Then loss(theta + h) ~ loss + 2 (J^T r).h + h.(J^T J).h.
    """
    names = objective.model.names
    jtj, jtr, rr = np.zeros((len(names), len(names))), np.zeros(len(names)), 0.0
    for data in objective.chunks(CHUNK):
        raw = objective.model.raw(theta)
        leaves = [raw[n] for n in names]
        dr.enable_grad(leaves)
        r = objective.residuals(raw, data)
        columns = []
        for x in leaves:
            dr.forward_from(x, flags=KEEP_GRAPH)
            columns.append(dr.grad(r))
            dr.clear_grad(r)
        r = dr.detach(r)
        # Per channel, the parameters it depends on: autodiff leaves the others' tangents
        # literal zeros (a per-channel k_d or C entry touches one channel only), so a
        # diagonal 3-lobe Lafortune has 16 of its 42 columns per channel.
        used = [[k for k, c in enumerate(columns) if not _is_zero(c[ch])] for ch in range(3)]
        dr.eval(r, [columns[k][ch] for ch in range(3) for k in used[ch]])
        for ch in range(3):
            rows = np.array(r[ch], dtype=np.float32)
            jac_t = np.empty((len(used[ch]), rows.size), dtype=np.float32)
            for i, k in enumerate(used[ch]):
                jac_t[i] = np.array(columns[k][ch], dtype=np.float32)
            # A derivative that overflowed float32 (a lobe of exponent 1e4 and more, far
            # from its peak's samples) says nothing usable: 0, so that the step is damped
            # in that parameter instead of every entry of J^T J turning NaN.
            jac_t[~np.isfinite(jac_t)] = 0.0
            # Each row scaled to max |.| = 1 before the float32 product: a parameter far
            # out (a lobe's huge exponent) has derivatives whose squares overflow float32.
            s = np.max(np.abs(jac_t), axis=1, initial=0.0).astype(np.float64)
            s = np.where(s > 0, s, 1.0)
            jac_t /= s[:, None].astype(np.float32)
            jtj[np.ix_(used[ch], used[ch])] += (jac_t @ jac_t.T) * np.outer(s, s)
            jtr[used[ch]] += (jac_t @ rows) * s
            rows = rows.astype(np.float64)
            rr += float(rows @ rows)
    scale = 1.0 / (3 * objective.n)
    return jtj * scale, jtr * scale, rr * scale


def _is_zero(x):
    """Whether a traced Float is the literal 0 (a derivative known to vanish, never computed)."""
    return x.state == dr.VarState.Literal and x[0] == 0


def levenberg_marquardt(objective, theta, iterations=100, ftol=1e-7, on_step=None):
    """Refine ``theta`` (raw parameters) by at most ``iterations`` damped Gauss-Newton steps.

    Stops when an accepted step lowers the loss by less than ``ftol`` (relative), or when
    MAX_REJECTIONS steps in a row fail to lower it. ``on_step(loss)`` is called after each
    accepted step. Returns (theta, losses after each accepted step).
    """
    theta = np.array(theta, dtype=np.float64)
    jtj, jtr, _ = normal_equations(objective, theta)
    # Trial points are judged by objective.value (float32 reduction): so is the start.
    loss = objective.value(theta)
    mu, nu, history = TAU * float(np.max(np.diag(jtj))), 2.0, []
    for _ in range(int(iterations)):
        # diag(J^T J) floored, so that a parameter the data do not see is still damped.
        scaling = np.maximum(np.diag(jtj), 1e-12 * max(float(np.max(np.diag(jtj))), 1e-30))
        try:
            h = np.linalg.solve(jtj + mu * np.diag(scaling), -jtr)
        except np.linalg.LinAlgError:
            h = None
        trial = objective.value(theta + h) if h is not None else np.inf
        predicted = -(2.0 * (jtr @ h) + h @ jtj @ h) if h is not None else 0.0
        if not (np.isfinite(trial) and trial < loss and predicted > 0):
            mu, nu = mu * nu, nu * 2.0
            if nu > 2.0 ** MAX_REJECTIONS:
                break
            continue
        rho = (loss - trial) / predicted
        improvement = (loss - trial) / loss
        theta, loss = theta + h, trial
        history.append(loss)
        if on_step is not None:
            on_step(loss)
        mu, nu = mu * max(1.0 / 3.0, 1.0 - (2.0 * rho - 1.0) ** 3), 2.0
        if improvement < ftol:
            break
        jtj, jtr, _ = normal_equations(objective, theta)
    return theta, history
