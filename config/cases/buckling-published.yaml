# Clamped-clamped bilayer buckling (Section 7.4, Figs 12-13, 15): Lx/Ly = 10,
# electrode at Ly/2, 100x10 quadrilaterals, 6 kV. No imperfection: the
# inhomogeneous director rotation triggers the instability; inertia (Newmark)
# carries the solution through it (numerics.inertia).
case: buckling
preset: published
title: Clamped-clamped bilayer buckling, Lx/Ly = 10, y_e = Ly/2
material:
  r: 1.5
  theta0: 5.0
  # Director rotational viscosity γ1 (beyond the paper, which has none): lets θ
  # pass folds of the pointwise balance h(θ) = 0 in finite time. Set 0.0 to
  # reproduce the published scripts, which stop near 5.4 kV.
  rotational_viscosity: 1000.0
geometry:
  aspect_ratio: 10
  electrode_height: 0.5
  nx: 100
  ny: 10
loading:
  rate: 1.0
  phi_max: 6000.0
  steps: 200
numerics:
  inertia: true
  max_cuts: 12
