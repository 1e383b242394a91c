"""Independent numpy reference for the mu(I) Couette cell (docs/physics.md 4.1).

Shared by run_benchmark.py (granflow verification) and peers/ (the FEniCSx
peer), so both compare against the same construction.  numpy only; no
granflow code is used.
"""

import math

import numpy as np

# Scene constants (scenes/couette.prm, Table 6.2); used by the independent
# reference and for normalisation.  They are cross-checked against each run's
# parameters.prm.
RI, RO = 0.05, 0.1
P0, OMEGA0 = 100.0, 0.5
D, RHO = 2.2e-3, 2000.0
MU_S, DMU, I0 = 0.16, 0.24, 0.07


# ----------------------------------------------------------------------------
# independent mu(I) Couette reference (numpy only), docs/physics.md 4.1
# ----------------------------------------------------------------------------

class PyReference:
    """tau(r) = T / r^2, mu = tau / p, |gdot| from mu(I) (with
    |gdot|_reg = sqrt(gdot^2 + eps^2)), omega(r) = int_r^Ro gdot / s ds,
    T the root of omega(Ri) = Omega.  Written independently of
    continuum/couette_reference.cc (integration in ln gdot, bisection)."""

    def __init__(self, omega, p=P0, eps=0.0):
        self.p, self.eps, self.omega = p, eps, omega
        self.S = math.sqrt(p / RHO) / D  # gdot = I * S
        self.T = self._solve_T()

    def tau(self, g):
        gr = np.sqrt(g * g + self.eps ** 2)
        I = gr / self.S
        mu = MU_S + DMU * I / (I0 + I)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(gr > 0, self.p * mu * g / np.where(gr > 0, gr, 1.0), self.p * MU_S)

    def dtau(self, g):
        gr = np.sqrt(g * g + self.eps ** 2)
        I = gr / self.S
        mu = MU_S + DMU * I / (I0 + I)
        dmu_dI = DMU * I0 / (I0 + I) ** 2
        return self.p * (dmu_dI * I * g * g + mu * self.eps ** 2) / np.maximum(gr, 1e-300) ** 3 \
            if self.eps > 0 else self.p * dmu_dI / self.S

    def g_of_tau(self, tau):
        tau = np.atleast_1d(np.asarray(tau, float))
        g = np.zeros_like(tau)
        if self.eps == 0.0:
            mu = tau / self.p
            flow = mu > MU_S
            I = I0 * (mu[flow] - MU_S) / (MU_S + DMU - mu[flow])
            g[flow] = I * self.S
            return g
        lo, hi = np.zeros_like(tau), np.full_like(tau, max(self.eps, 1e-3 * self.S))
        for _ in range(200):
            bad = self.tau(hi) < tau
            if not bad.any():
                break
            hi[bad] *= 4
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            up = self.tau(mid) < tau
            lo, hi = np.where(up, mid, lo), np.where(up, hi, mid)
        return 0.5 * (lo + hi)

    def _omega_table(self, T, n=40000):
        g_in = float(self.g_of_tau(T / RI ** 2)[0])
        g_out = float(self.g_of_tau(T / RO ** 2)[0])
        lo = max(g_out, 1e-16 * self.S)
        u = np.linspace(math.log(lo), math.log(g_in), n)
        g = np.exp(u)
        f = g * g * self.dtau(g) / (2 * self.tau(g))  # d omega / d ln g
        om = np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(u))])
        return g, om

    def omega_inner_for(self, T):
        return self._omega_table(T)[1][-1]

    def _solve_T(self):
        tmax = (MU_S + DMU) * self.p * RI ** 2 * (1 - 1e-13)
        if self.omega_inner_for(tmax) < self.omega:
            return float("nan")
        lo, hi = 0.0, tmax
        for _ in range(64):
            mid = 0.5 * (lo + hi)
            if self.omega_inner_for(mid) < self.omega:
                lo = mid
            else:
                hi = mid
        return 0.5 * (lo + hi)

    def profile(self, r):
        g_tab, om_tab = self._omega_table(self.T)
        g = self.g_of_tau(self.T / r ** 2)
        om = np.interp(np.log(np.maximum(g, g_tab[0])), np.log(g_tab), om_tab)
        om[g <= g_tab[0]] = 0.0
        return r * om, g

    def yield_radius(self):
        return min(RO, math.sqrt(self.T / (MU_S * self.p)))


def omega_max(p=P0, eps_hat=0.0):
    """Largest Omega for which the reference construction (with its cap
    T < sup(mu) p Ri^2 (1 - 1e-13)) has a root."""
    ref = PyReference.__new__(PyReference)
    ref.p, ref.S = p, math.sqrt(p / RHO) / D
    ref.eps = 0.0
    return ref.omega_inner_for((MU_S + DMU) * p * RI ** 2 * (1 - 1e-13))


# ----------------------------------------------------------------------------
