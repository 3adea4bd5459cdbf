# Buckling in the second mode (Section 7.4, Figs 14, 16): Lx/Ly = 14, electrode
# at Ly/3, fast ramp (10 1/s). The mesh is graded so a node row lies on y_e.
case: buckling
preset: published
title: Clamped-clamped bilayer buckling, Lx/Ly = 14, y_e = Ly/3, fast ramp
material:
  r: 1.5
  theta0: 5.0
  # Director rotational viscosity γ1 (beyond the paper, which has none): lets θ
  # pass folds of the pointwise balance h(θ) = 0 in finite time. Set 0.0 to
  # reproduce the published scripts, which stop near 5.4 kV.
  rotational_viscosity: 1000.0
geometry:
  aspect_ratio: 14
  electrode_height: 0.3333333333333333
  nx: 140
  ny: 10
loading:
  rate: 10.0
  phi_max: 9000.0
  steps: 200
numerics:
  inertia: true
  max_cuts: 12
