# Default sweep of the cortex pipeline (`snakemake -j2`, <= 15 min on 2 cores); checked against
# config/schema.yaml at start-up (closed: an unknown key anywhere stops the run, naming it).
# Another sweep: `snakemake -j2 --configfile my.yaml` -- its keys are merged over these (lists
# are replaced). config/paper.yaml is the full study, .test/config.yaml the seconds-long CI one.
# Units: lengths in R, viscosities in eta_s, times in t_a = eta_s/zeta0.

# Sphere validation against the exact spherical-harmonic flows (MODEL.md section 3).
validation:
  sizes: [162, 642, 2562]        # icosphere nodes 10*4**k + 2; the convergence order is fitted over these
  methods: [collocation, least-squares]
  modes: [fixed, deformable]     # fixed: v^n = 0 | deformable: volume-conserving
  eta_b_ratios: [0.5, 1.0, 2.0]  # eta_b / eta_s
  fits:                          # local surface fits: degree 2, 1-ring is the seed's method
    - {degree: 2, rings: 1}
    - {degree: 4, rings: 2}
  reference_neighbours: [0]
  seed: 1                        # seed of the l = 2..4 mode mixture of zeta
  eta_cb: 0.0                    # bending viscosity [eta_s R^2]

# The seed's Figure S1 question: does the result depend on which neighbour fixes the frame?
reference_neighbour:
  sizes: [642]
  methods: [collocation]
  modes: [fixed, deformable]
  eta_b_ratios: [1.0]
  fits: [{degree: 2, rings: 1}]
  reference_neighbours: [0, 1, 2, 3, 4]
  seed: 1
  eta_cb: 0.0

# Base run config of every trajectory (keys of cortex/schemas/run.yaml; missing keys take the
# package defaults). The swept keys (model, mesh.n_nodes / mesh.n_intervals, physics.eta_b,
# active.zeta_hat, physics.eta_cb, time.dt, time.integrator) are set per run.
run:
  scene: furrow
  physics: {eta_s: 1.0, eta_b: 1.0, eta_cb: 1.0e-6, friction: 0.0, shear_rate: 0.0}
  active: {zeta0: 1.0, zeta_hat: 9.0, sigma: 10.0, p: 2.0}
  time: {integrator: explicit-euler, dt: 2.0e-3, t_end: 0.5, furrow_stop: 0.3, save_every: 25}
  solver: {method: collocation, fit_degree: 2, fit_rings: 1}
  output: {checkpoint_every: 0, compression: true}

# Furrow trajectories over eta_b/eta_s x zeta_hat, 3D against the axisymmetric model. Each grid
# entry is a Cartesian product; resolution = mesh.n_nodes (3d) or mesh.n_intervals (axisymmetric).
# 3D: explicit Euler at 642 nodes (stable below dt ~ 2.7e-3), the linearly implicit step at
# 2562 nodes (5x the explicit limit of 642 nodes, 16x that of 2562), to t = 0.5.
furrow:
  run: {}
  grid:
    - {model: 3d, resolution: [642], eta_b_ratio: [0.5, 1.0, 2.0], zeta_hat: [3.0, 9.0],
       dt: [2.0e-3], integrator: [explicit-euler]}
    - {model: 3d, resolution: [2562], eta_b_ratio: [0.5, 1.0, 2.0], zeta_hat: [3.0, 9.0],
       dt: [1.0e-2], integrator: [linearly-implicit]}
    - {model: axisymmetric, resolution: [200], eta_b_ratio: [0.5, 1.0, 2.0], zeta_hat: [3.0, 9.0],
       dt: [1.0e-3], integrator: [explicit-euler]}

# Accuracy against speed: furrow radius at `time` against the reference run, per wall time.
accuracy:
  run: {}
  time: 0.5
  eta_b_ratio: 1.0
  zeta_hat: 9.0
  reference: {model: axisymmetric, resolution: 200, dt: 2.5e-4, integrator: explicit-euler}
  grid:
    - {model: 3d, resolution: [162, 642], dt: [2.0e-3, 1.0e-3], integrator: [explicit-euler]}
    - {model: 3d, resolution: [642, 2562], dt: [1.0e-2, 5.0e-3], integrator: [linearly-implicit]}
    - {model: 3d, resolution: [2562], dt: [1.0e-2], integrator: [implicit-midpoint, bdf2]}
    - {model: axisymmetric, resolution: [100, 200], dt: [4.0e-3, 2.0e-3, 1.0e-3], integrator: [explicit-euler]}
    - {model: axisymmetric, resolution: [200], dt: [1.0e-2, 4.0e-3], integrator: [linearly-implicit, rosenbrock2]}

# Stability map (issue 11): one bisection job per (N, eta_cb, integrator) of the grid
# (`cortex stability`): the largest stable dt of the furrow to run.time.t_end, the grid's dt the
# first trial, widened by `growth` (at most to t_end/min_steps) until bracketed, bisected to `rtol`;
# `linear`: also the linear estimate (eigenvalues of dv^n/dw on the initial shape and at t_end,
# ~100 flow solves each). Measured: explicit dt_max = 0.56-0.67 x the initial-shape estimate.
# With min_steps 8 at t_end 0.3 no trial exceeds 0.0375: the implicit cells are stable to it.
stability:
  run: {time: {t_end: 0.3}}
  bisection: {rtol: 0.15, growth: 4.0, max_trials: 10, min_steps: 8, divergence: 2.0,
              linear: true}
  grid:
    - {model: 3d, resolution: [162, 642], eta_cb: [0.0, 1.0e-6, 1.0e-3], dt: [2.0e-3],
       integrator: [explicit-euler]}
    - {model: 3d, resolution: [642], eta_cb: [1.0e-6], dt: [1.2e-2], integrator: [linearly-implicit, bdf2]}

# E2 of the sphere validation against eta_b/eta_s (issue 11, large viscosity ratios): cases of
# rule validate_sphere (shared with the validation grid), one figure. Measured usable range:
# cortex.flow.USABLE_RATIO_MIN .. USABLE_RATIO.
viscosity_ratio:
  sizes: [162, 642]
  methods: [collocation]
  modes: [fixed, deformable]
  eta_b_ratios: [0.01, 1.0, 30.0, 1000.0]
  fits: [{degree: 2, rings: 1}]
  reference_neighbours: [0]
  seed: 1
  eta_cb: 0.0

# Reachable furrow depth (cortex.depth): 3D furrow runs until they fail, reach the furrow stop
# (0.1 R) or t_end, without and with tangential mesh regularisation (mesh.regularisation); 642
# nodes here (about 1.5 min on 2 cores), 2562 in config/paper.yaml. Explicit Euler below its
# step limit (2.7e-3 at 642 nodes), the implicit steps far beyond it.
depth:
  run: {time: {t_end: 3.0, furrow_stop: 0.1, save_every: 100}}
  regularisations: [none, isotropic]
  fits: [{degree: 2, rings: 1}]
  grid:
    - {resolution: [642], dt: [2.0e-3], integrator: [explicit-euler]}
    - {resolution: [642], dt: [2.5e-2], integrator: [bdf2, linearly-implicit]}

# Cost against N (cortex bench scaling): the cold flow solve, a warm furrow step and the peak
# memory per size, as a log-log figure (config/paper.yaml: up to 40962 nodes).
scaling: {sizes: [162, 642, 2562], steps: 5, repeats: 3}

figures:
  meridians: {eta_b_ratio: 1.0, zeta_hat: 9.0, times: [0.0, 0.25, 0.5]}
  dpi: 150

# pyvista off-screen renders of one 3D furrow run (coloured by zeta and by v^n) and an animation.
renders: {enabled: true, eta_b_ratio: 1.0, zeta_hat: 9.0, times: [0.0, 0.25, 0.5], fps: 10}

# What one job may use (cluster scheduling); runtime in minutes.
resources:
  light: {mem_mb: 1000, runtime: 10}
  solve: {mem_mb: 2000, runtime: 30}
  simulate: {mem_mb: 4000, runtime: 120}
