"""pytdek: initial conditions, analysis and plots for tdek.

tdek simulates tidal disruptions of stars by Kerr black holes with the method of
Tejeda, Gafton, Rosswog & Miller (2017): Newtonian SPH and self-gravity, exact Kerr
kinematics in Cartesian-like Boyer-Lindquist or Kerr-Schild coordinates.

The Fortran engine's routines are in the private extension ``pytdek._tdek``; the
public modules wrap them with numpy-friendly signatures.
"""

__version__ = "0.6.5"
