"""Hertzian point contact of a ball with its raceways: K of the ball load Q = K delta^1.5.

Pure Python (no SciPy: the complete elliptic integrals by the arithmetic-geometric mean), SI
units (m, Pa, N). The geometry comes from :class:`~bearing_ros.physics.bearing.Bearing`.

References:
    T. A. Harris, M. N. Kotzalas, *Rolling Bearing Analysis*, 5th ed. (curvature sums, eqs. for
    the contact ellipse and the load-deflection constant K of Q = K delta^1.5).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .bearing import Bearing, BearingError

STEEL_YOUNGS_PA = 2.08e11
"""Young's modulus of bearing steel, Pa (balls and races; the model's default, read there)."""
STEEL_POISSON = 0.3
"""Poisson's ratio of bearing steel."""


@dataclass(frozen=True)
class HertzContact:
    """Point contact of a ball with one raceway.

    Attributes:
        curvature_sum: sum of the four principal curvatures, 1/m.
        curvature_difference: F(rho), dimensionless.
        ellipticity: k = a / b of the contact ellipse.
        delta_star: dimensionless deflection delta* (Harris).
        stiffness: K of Q = K delta^1.5, N/m^1.5.
    """

    curvature_sum: float
    curvature_difference: float
    ellipticity: float
    delta_star: float
    stiffness: float


def _curvatures(bearing: Bearing, race: str) -> tuple[float, float, float, float]:
    """Principal curvatures (rho_I1, rho_II1, rho_I2, rho_II2) of ball (1) and raceway (2), 1/m.

    Direction I is the rolling direction, II the transverse (groove) direction; a concave surface
    has negative curvature.
    """
    d_b = bearing.ball_diameter
    rho_ball = 2.0 / d_b
    if race == "inner":
        rho_roll = 2.0 / bearing.inner_raceway
        rho_groove = -1.0 / (bearing.inner_groove_ratio * d_b)
    elif race == "outer":
        rho_roll = -2.0 / bearing.outer_raceway
        rho_groove = -1.0 / (bearing.outer_groove_ratio * d_b)
    else:
        raise ValueError(f"race must be 'inner' or 'outer', got {race!r}")
    return rho_ball, rho_ball, rho_roll, rho_groove


def elliptic_ke(m: float) -> tuple[float, float]:
    """Complete elliptic integrals of the first and second kind, K(m) and E(m), parameter
    ``m`` = e^2 in [0, 1), by the arithmetic-geometric mean (Abramowitz and Stegun 17.6):
    a0 = 1, b0 = sqrt(1 - m), c0 = sqrt(m); K = pi / (2 a_N), E = K (1 - sum 2^(n-1) c_n^2).
    Converges quadratically; exact to rounding (tested against ``scipy.special.ellipk`` and
    ``ellipe``), in plain Python so that the bearing's facts need no SciPy."""
    if not 0.0 <= m < 1.0:
        raise ValueError(f"elliptic parameter m must lie in [0, 1), got {m!r}")
    a, b, weight = 1.0, math.sqrt(1.0 - m), 0.5
    total = weight * m
    while abs(a - b) > 4e-16 * a:  # a few ulps: rounding keeps a and b from meeting exactly
        a, b, c = 0.5 * (a + b), math.sqrt(a * b), 0.5 * (a - b)
        weight *= 2.0
        total += weight * c * c
    big_k = math.pi / (2.0 * a)
    return big_k, big_k * (1.0 - total)


def _ellipse_f(k: float) -> float:
    """F(rho) as a function of ellipticity k: ((k^2 + 1) E - 2 K) / ((k^2 - 1) E)."""
    big_k, big_e = elliptic_ke(1.0 - 1.0 / (k * k))
    return ((k * k + 1) * big_e - 2 * big_k) / ((k * k - 1) * big_e)


def _ellipticity(f_rho: float) -> float:
    """The ellipticity k in (1, 1e4) with F(rho)(k) = ``f_rho`` in (0, 1): bisection (F rises
    with k) to a bracket of 1e-14 + 1e-15 k."""
    low, high = 1.0 + 1e-12, 1e4
    while high - low > 1e-14 + 1e-15 * high:
        mid = 0.5 * (low + high)
        if _ellipse_f(mid) < f_rho:
            low = mid
        else:
            high = mid
    return 0.5 * (low + high)


def hertz_point_contact(rho_sum: float, f_rho: float, youngs_pa: float = STEEL_YOUNGS_PA,
                        poisson: float = STEEL_POISSON) -> HertzContact:
    """Exact Hertz point contact of two bodies of the same elastic material.

    Solves F(rho) = ((k^2+1) E(e) - 2 K(e)) / ((k^2-1) E(e)), e^2 = 1 - 1/k^2, for the ellipticity
    k with complete elliptic integrals K, E (:func:`elliptic_ke`), then
    delta* = (2 K / pi) (pi / (2 k^2 E))^(1/3) and, with E' = E_young / (1 - nu^2),
    K_p = (2^1.5 / 3) E' (sum rho)^(-1/2) (delta*)^(-3/2), so that Q = K_p delta^1.5
    (Q in N, delta the mutual approach in m). F(rho) = 0 is the circular contact, k = 1.

    Args:
        rho_sum: curvature sum, 1/m.
        f_rho: curvature difference F(rho), in [0, 1).
    """
    if not (rho_sum > 0 and 0 <= f_rho < 1):
        raise BearingError("curvature sum must be > 0 and F(rho) in [0, 1); "
                           f"got {rho_sum}, {f_rho}")
    if f_rho == 0.0:
        k, big_k, big_e = 1.0, math.pi / 2, math.pi / 2
    else:
        k = _ellipticity(f_rho)
        big_k, big_e = elliptic_ke(1.0 - 1.0 / (k * k))
    delta_star = (2 * big_k / math.pi) * (math.pi / (2 * k * k * big_e)) ** (1 / 3)
    e_prime = youngs_pa / (1 - poisson**2)
    stiffness = 2**1.5 / 3 * e_prime * rho_sum**-0.5 * delta_star**-1.5
    return HertzContact(rho_sum, f_rho, k, delta_star, stiffness)


def hertz_contact(bearing: Bearing, race: str, youngs_pa: float = STEEL_YOUNGS_PA,
                  poisson: float = STEEL_POISSON) -> HertzContact:
    """Hertz contact of a ball with the inner or outer raceway (curvatures per Harris).

    sum rho = rho_I1 + rho_II1 + rho_I2 + rho_II2 and
    F(rho) = ((rho_I1 - rho_II1) + (rho_I2 - rho_II2)) / sum rho; see :func:`hertz_point_contact`.
    """
    r_i1, r_ii1, r_i2, r_ii2 = _curvatures(bearing, race)
    rho_sum = r_i1 + r_ii1 + r_i2 + r_ii2
    f_rho = ((r_i1 - r_ii1) + (r_i2 - r_ii2)) / rho_sum
    return hertz_point_contact(rho_sum, f_rho, youngs_pa, poisson)


def series_stiffness(k_inner: float, k_outer: float) -> float:
    """Combined ball stiffness of inner and outer contacts in series, N/m^1.5.

    K = ((1/K_i)^(2/3) + (1/K_o)^(2/3))^(-3/2), since the deflections add at equal load.
    """
    return ((1 / k_inner) ** (2 / 3) + (1 / k_outer) ** (2 / 3)) ** -1.5


def ball_stiffness(bearing: Bearing, youngs_pa: float = STEEL_YOUNGS_PA,
                   poisson: float = STEEL_POISSON) -> float:
    """Total inner + outer Hertzian stiffness of one ball, N/m^1.5."""
    return series_stiffness(hertz_contact(bearing, "inner", youngs_pa, poisson).stiffness,
                            hertz_contact(bearing, "outer", youngs_pa, poisson).stiffness)
