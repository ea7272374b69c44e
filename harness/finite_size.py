"""The large-N limit of an observable from a size sweep: ``value(N) = a + b N^-p`` (p = 1/2 by
default: the relative fluctuation of an N-disc sample), weighted by the errors.

:func:`fit` is a weighted least-squares line in ``x = N^-p`` with weights ``1/se^2`` (the errors
are taken as right: the covariance is not rescaled by the fit's chi^2). It gives ``a`` (the
limit) with its standard error, ``b`` with its own, and the goodness of fit: ``chi^2`` on
``n - 2`` degrees of freedom and its p-value. It extrapolates only when that is justified:

* ``too few sizes``: fewer than 3 sizes with a value and an error (no degree of freedom left);
* ``poor fit``: ``p < level``: the form does not describe the series (no limit given);
* ``no trend``: ``|b| <= t se_b``: the sizes agree within their errors; no extrapolation, the
  error-weighted mean of all sizes stands in for the limit;
* ``extrapolated``: ``a ± se_a``.

:func:`smallest_size` then gives, per tolerance, the smallest N from which on every size is
within the tolerance of the limit with its error: ``|v_N - a| + z sqrt(se_N^2 + se_a^2) <= tol``
(z the two-sided normal quantile of ``level``; ``se_a`` is correlated with the ``se_N`` it is
made of, so the sum in quadrature is conservative).
"""
from __future__ import annotations

import math
from typing import Optional, Sequence

import numpy as np

FORM = "value = a + b N^-{p:g}, weighted least squares (weights 1/se^2), chi^2 goodness of fit"


def fit(sizes: Sequence[float], values: Sequence[Optional[float]],
        stderrs: Sequence[Optional[float]], *, exponent: float = 0.5,
        level: float = 0.01) -> dict:
    """The fit of one observable against the size (see the module docstring); ``sizes`` in
    discs, values and errors in the observable's unit. The result always has ``status``,
    ``form`` and ``n_sizes``; ``limit``/``limit_stderr`` are set for 'extrapolated' and 'no
    trend' (the weighted mean), None otherwise."""
    from scipy.stats import chi2 as chi2_dist
    from scipy.stats import norm

    rows = [(float(n), float(v), float(s)) for n, v, s in zip(sizes, values, stderrs)
            if v is not None and s is not None and s > 0 and math.isfinite(v)]
    out: dict = {"form": FORM.format(p=exponent), "exponent": exponent, "level": level,
                 "n_sizes": len(rows), "limit": None, "limit_stderr": None}
    if len(rows) < 3:
        out.update(status="too few sizes",
                   reason=f"{len(rows)} size(s) with a value and an error; the fit needs 3")
        return out
    n, y, se = (np.array(c) for c in zip(*rows))
    x = n ** (-exponent)
    w = 1.0 / se ** 2
    design = np.stack([np.ones_like(x), x], axis=1)
    cov = np.linalg.inv(design.T @ (design * w[:, None]))
    a, b = cov @ (design.T @ (w * y))
    chi2 = float(np.sum(w * (y - a - b * x) ** 2))
    dof = len(rows) - 2
    p_value = float(chi2_dist.sf(chi2, dof))
    se_a, se_b = math.sqrt(cov[0, 0]), math.sqrt(cov[1, 1])
    z = float(norm.ppf(1.0 - level / 2.0))
    wmean = float(np.sum(w * y) / np.sum(w))
    out.update(a=float(a), stderr_a=se_a, b=float(b), stderr_b=se_b, chi2=chi2, dof=dof,
               p_value=p_value, z=z, weighted_mean=wmean,
               weighted_mean_stderr=float(1.0 / math.sqrt(np.sum(w))))
    if p_value < level:
        out.update(status="poor fit", reason=f"chi^2 = {chi2:.3g} on {dof} dof, p = {p_value:.2g} "
                                             f"< {level:g}: the form does not fit; no limit")
    elif abs(b) <= z * se_b:
        out.update(status="no trend", limit=wmean, limit_stderr=out["weighted_mean_stderr"],
                   reason=f"|b| = {abs(b):.3g} <= {z:.2f} x {se_b:.3g}: no size dependence "
                          "resolved; the weighted mean of all sizes, not an extrapolation")
    else:
        out.update(status="extrapolated", limit=float(a), limit_stderr=se_a,
                   reason=f"chi^2 = {chi2:.3g} on {dof} dof (p = {p_value:.2g})")
    return out


def smallest_size(result: dict, sizes: Sequence[float], values: Sequence[Optional[float]],
                  stderrs: Sequence[Optional[float]], tolerance: float) -> Optional[float]:
    """The smallest size from which on every size is within ``tolerance`` of the fit's limit
    (with the error of both, see the module docstring); None without a limit or when even the
    largest size is not within it."""
    limit, se_limit = result.get("limit"), result.get("limit_stderr") or 0.0
    if limit is None:
        return None
    z = result.get("z", 2.576)
    best = None
    for n, v, s in sorted(zip(sizes, values, stderrs), key=lambda t: -float(t[0])):
        if v is None or s is None:
            return best
        if abs(float(v) - limit) + z * math.hypot(float(s), se_limit) > tolerance:
            return best
        best = float(n)
    return best
