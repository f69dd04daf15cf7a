"""What is computed from the model and from runs: metrics, the stability proof's checks, sampling.

``metrics`` (overshoot, settling, RMSE, chattering, …), ``lyapunov`` (the
proof's parts checked numerically), ``sampling`` (sampled-data accuracy of the
super-twisting loops) and ``pid_scan`` (the PID's equilibria and sampled-loop
spectra).
"""
from flexexo.analysis.sampling import accuracy_orders, sampled_sup

__all__ = ["accuracy_orders", "sampled_sup"]
