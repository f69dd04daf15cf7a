"""Numerical checks of the paper's stability analysis (Section 3).

The closed loop on the sliding variable, Eq. (13), in the coordinates
``γ1 = s``, ``γ2 = z / k1``:

    γ̇1 = k1 (γ2 − ⌈γ1⌋^(1+λ)),   γ̇2 = −(k2/k1) ⌈γ1⌋^(1+2λ) + φ̇(t)/k1,

with ``⌈a⌋^p = |a|^p sign(a)``. Everything here is numeric (numpy/scipy):
homogeneity degrees fitted from dilated points, the lemmas sampled, each step
of the proof where a lemma is applied (Eqs. 15–28) sampled as printed, the
constants of Lemma 4 maximized on the homogeneous sphere, Theorem 1's bound,
and the ultimate bounds that simulation gives. For λ = −1/2, the
super-twisting algorithm: its published gain conditions (as reached), the
feasibility boundary of the quadratic-Lyapunov LMI in closed form, and the
worst-case perturbation's half-turn, in closed form and simulated.

In parts, as the proof goes: ``homogeneity`` (Eq. (13), V, H, degrees),
``lemmas`` (Lemmas 1–4), ``theorem`` (Theorem 1 and simulation of Eq. (13)),
``proof`` (each step of the proof, Eqs. (15)–(28)) and ``literature`` (the
super-twisting algorithm at λ = −1/2). This face hands their names on.
"""
from flexexo.analysis.lyapunov.homogeneity import (spow, vector_field, V, P1, P2, H, dV_dgamma2,
                                                   Vdot, fit_degree, fit_field_degree, weights)
from flexexo.analysis.lyapunov.lemmas import (sample_lemma1, sample_lemma2, sample_lemma3,
                                              max_ratio, lemma4_constants, max_vdot_over_h,
                                              sphere_points, vdot_over_h_on_sphere)
from flexexo.analysis.lyapunov.theorem import (theorem1_bound, convergence_time_bound,
                                               convergence_time, ultimate_bounds, balance_scaling,
                                               quasi_static_rate)
from flexexo.analysis.lyapunov.proof import (ProofStep, StepCheck, PROOF_STEPS, proof_points,
                                             proof_step_sides, proof_step_margin, check_proof_step,
                                             eps1_min, eps23_min, proof_gain_condition,
                                             proof_k1_min)
from flexexo.analysis.lyapunov.literature import (moreno_osorio_condition, sta_lmi_boundary,
                                                  sta_lmi_certificate, sta_lmi_boundary_numeric,
                                                  STA_PERTURBATIONS, sta_half_turn,
                                                  sta_worst_case_boundary, sta_worst_case_run)

__all__ = ["spow", "vector_field", "V", "P1", "P2", "H", "dV_dgamma2", "Vdot", "fit_degree",
           "fit_field_degree", "weights", "sample_lemma1", "sample_lemma2", "sample_lemma3",
           "max_ratio", "lemma4_constants", "max_vdot_over_h", "sphere_points",
           "vdot_over_h_on_sphere", "theorem1_bound",
           "convergence_time_bound", "convergence_time", "ultimate_bounds", "balance_scaling",
           "quasi_static_rate", "ProofStep", "StepCheck", "PROOF_STEPS", "proof_points",
           "proof_step_sides", "proof_step_margin", "check_proof_step", "eps1_min", "eps23_min",
           "proof_gain_condition", "proof_k1_min", "moreno_osorio_condition", "sta_lmi_boundary",
           "sta_lmi_certificate", "sta_lmi_boundary_numeric", "STA_PERTURBATIONS", "sta_half_turn",
           "sta_worst_case_boundary", "sta_worst_case_run"]
