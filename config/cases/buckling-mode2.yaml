# Buckling in the second mode (Section 7.4, Figs 14, 16): Lx/Ly = 14, electrode
# at Ly/3, fast ramp (10 1/s). The mesh is graded so a node row lies on y_e.
case: buckling
preset: published
title: Clamped-clamped bilayer buckling, Lx/Ly = 14, y_e = Ly/3, fast ramp
material:
  r: 1.5
  theta0: 5.0
  # Director rotational viscosity γ1 (beyond the paper, which has none). The
  # spectrum hardly depends on it (mode case: critical load 3920.6 V, and
  # 3918.8 V with γ1 = 0 on the published mesh): it is left out of the stability tangent. It is
  # what lets a step leave an equilibrium that has become unstable (a viscous
  # step grows an unstable θ-coupled mode; with γ1 = 0 and the negligible
  # published inertia, Newton stays on the unstable path). 0.0 reproduces the
  # published scripts' equations.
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
  # follow the mode that the tangent finds unstable first (see README, Stability)
  branch_switching: true
