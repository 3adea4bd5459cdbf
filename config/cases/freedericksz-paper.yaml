# Fréedericksz transition (Section 7.2) with the paper's Tables 1-2: six Maxwell
# branches (τ up to 2500 s). μ_a and inertia are not given in the paper; the
# preset takes the published scripts' values (recorded in the output).
case: freedericksz
preset: paper
title: Fréedericksz transition, paper Tables 1-2
material:
  r: 1.5
  theta0: 5.0
loading:
  rate: 1.0
  phi_max: 12000.0
  steps: 200
