"""The paper's numbers, written once, each with the sentence it comes from.

F. Radjai and S. Roux, "Turbulent-like fluctuations in quasistatic flow of granular media",
Phys. Rev. Lett. 89, 064302 (2002); the sentences used are quoted in docs/observables.md §3.10. The figures carry no data,
so only the values stated in the text are here.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PaperValue:
    """A number stated in the paper's text."""

    observable: str
    value: float
    sentence: str


PAPER_VALUES: dict[str, PaperValue] = {
    v.observable: v
    for v in (
        PaperValue("solid_fraction", 0.8,
                   "The solid fraction and the average coordination number in the steady state "
                   "were about 0.8 and 3.8, respectively."),
        PaperValue("coordination", 3.8,
                   "The solid fraction and the average coordination number in the steady state "
                   "were about 0.8 and 3.8, respectively."),
        PaperValue("flatness_short", 5.0,
                   "The values of F as a function of tau, shown in Fig. 3, are consistent with zero "
                   "at large tau (tau > 0.2) and rises to 5 for our finest time resolution "
                   "(tau = 10^-7)."),
        PaperValue("flatness_long", 0.0,
                   "The values of F as a function of tau, shown in Fig. 3, are consistent with zero "
                   "at large tau (tau > 0.2) and rises to 5 for our finest time resolution "
                   "(tau = 10^-7)."),
        PaperValue("spectral_exponent", 1.24,
                   "The exponent is beta ~ 1.24 ~ 5/4 over one decade (to be compared with the "
                   "exponent 5/3 as a hallmark of 3D turbulence for the spectrum of velocity "
                   "differences)."),
        PaperValue("diffusion_exponent", 0.9,
                   "This clearly corresponds to a superdiffusion behaviour, lambda ~ tau^alpha, with "
                   "alpha ~ 0.9 for both components over nearly 3 decades of strain."),
        PaperValue("diffusion_exponent_single", 0.9,
                   "Particle self-diffusivities exhibit a similar law."),
    )
}


def paper_value_problems(case) -> list[tuple[tuple, str]]:
    """Paper checks must name an observable the paper states a value for."""
    out = []
    for i, chk in enumerate(case.checks.paper):
        if chk.observable not in PAPER_VALUES:
            out.append((("checks", "paper", i, "observable"),
                        f"the paper states no value for '{chk.observable}'; "
                        f"known: {', '.join(PAPER_VALUES)}"))
    return out
