# The full study (`snakemake --profile workflow/profiles/slurm --configfile config/paper.yaml`):
# merged over config/config.yaml, every list here replaces the default one. Hours of CPU time;
# meant for a cluster. Units: lengths in R, viscosities in eta_s, times in t_a = eta_s/zeta0.

validation:
  sizes: [162, 642, 2562, 10242]
  methods: [collocation, least-squares]
  modes: [fixed, deformable]
  eta_b_ratios: [0.1, 0.5, 1.0, 2.0, 10.0]
  fits:
    - {degree: 2, rings: 1}
    - {degree: 3, rings: 2}
    - {degree: 4, rings: 2}
  reference_neighbours: [0]
  seed: 1
  eta_cb: 0.0

reference_neighbour:
  sizes: [642, 2562]
  methods: [collocation]
  modes: [fixed, deformable]
  eta_b_ratios: [1.0]
  fits: [{degree: 2, rings: 1}]
  reference_neighbours: [0, 1, 2, 3, 4, 5]
  seed: 1
  eta_cb: 0.0

run:
  scene: furrow
  physics: {eta_s: 1.0, eta_b: 1.0, eta_cb: 1.0e-6, friction: 0.0, shear_rate: 0.0}
  active: {zeta0: 1.0, zeta_hat: 9.0, sigma: 10.0, p: 2.0}
  time: {integrator: explicit-euler, dt: 1.0e-3, t_end: 3.0, furrow_stop: 0.3, save_every: 50}
  solver: {method: collocation, fit_degree: 2, fit_rings: 1}
  output: {checkpoint_every: 0, compression: true}

# explicit Euler: dt below the stability limit of each mesh (2.7e-3 at 642, 6e-4 at 2562 nodes);
# the linearly implicit and BDF2 steps far beyond it
furrow:
  run: {}
  grid:
    - {model: 3d, resolution: [642], eta_b_ratio: [0.25, 0.5, 1.0, 2.0, 4.0], zeta_hat: [3.0, 6.0, 9.0],
       dt: [2.0e-3], integrator: [explicit-euler]}
    - {model: 3d, resolution: [2562], eta_b_ratio: [0.25, 0.5, 1.0, 2.0, 4.0], zeta_hat: [3.0, 6.0, 9.0],
       dt: [5.0e-4], integrator: [explicit-euler]}
    - {model: 3d, resolution: [2562, 10242], eta_b_ratio: [0.25, 0.5, 1.0, 2.0, 4.0],
       zeta_hat: [3.0, 6.0, 9.0], dt: [5.0e-3], integrator: [linearly-implicit, bdf2]}
    - {model: axisymmetric, resolution: [200], eta_b_ratio: [0.25, 0.5, 1.0, 2.0, 4.0],
       zeta_hat: [3.0, 6.0, 9.0], dt: [1.0e-3], integrator: [explicit-euler]}

accuracy:
  run: {time: {t_end: 0.5}}
  time: 0.5
  eta_b_ratio: 1.0
  zeta_hat: 9.0
  reference: {model: axisymmetric, resolution: 400, dt: 1.25e-4, integrator: explicit-euler}
  grid:
    - {model: 3d, resolution: [162, 642], dt: [2.0e-3, 1.0e-3, 5.0e-4], integrator: [explicit-euler]}
    - {model: 3d, resolution: [2562], dt: [5.0e-4, 2.5e-4], integrator: [explicit-euler]}
    - {model: 3d, resolution: [642, 2562, 10242], dt: [2.0e-2, 1.0e-2, 5.0e-3],
       integrator: [linearly-implicit, implicit-midpoint, bdf2]}
    - {model: axisymmetric, resolution: [50, 100, 200, 400], dt: [4.0e-3, 2.0e-3, 1.0e-3, 5.0e-4],
       integrator: [explicit-euler]}
    - {model: axisymmetric, resolution: [200, 400], dt: [2.0e-2, 1.0e-2, 4.0e-3],
       integrator: [linearly-implicit, rosenbrock2]}

# One bisection job per cell: 3 N x 4 eta_cb x 4 integrators = 48 jobs (the grid's dt is the
# first trial: explicit Euler below its limit at each N, the implicit steps at 1e-2).
stability:
  run: {time: {t_end: 0.3}}
  bisection: {rtol: 0.1, growth: 4.0, max_trials: 12, min_steps: 8, divergence: 2.0,
              linear: true}
  grid:
    - {model: 3d, resolution: [642], eta_cb: [0.0, 1.0e-6, 1.0e-4, 1.0e-2], dt: [2.0e-3],
       integrator: [explicit-euler]}
    - {model: 3d, resolution: [2562], eta_cb: [0.0, 1.0e-6, 1.0e-4, 1.0e-2], dt: [5.0e-4],
       integrator: [explicit-euler]}
    - {model: 3d, resolution: [10242], eta_cb: [0.0, 1.0e-6, 1.0e-4, 1.0e-2], dt: [1.25e-4],
       integrator: [explicit-euler]}
    - {model: 3d, resolution: [642, 2562, 10242], eta_cb: [0.0, 1.0e-6, 1.0e-4, 1.0e-2], dt: [1.0e-2],
       integrator: [linearly-implicit, implicit-midpoint, bdf2]}

viscosity_ratio:
  sizes: [642, 2562, 10242]
  methods: [collocation]
  modes: [fixed, deformable]
  eta_b_ratios: [0.01, 0.1, 1.0, 10.0, 30.0, 100.0, 300.0, 1000.0]
  fits: [{degree: 2, rings: 1}]
  reference_neighbours: [0]
  seed: 1
  eta_cb: 0.0

# reachable depth: 642 and 2562 nodes (explicit Euler below the step limit of each mesh); with
# isotropic sweeps, flips and 30 % of the tangential flow the 2562-node furrow reaches R_f = 0.1
# (bdf2, dt = 1/66: t = 5.06 quartic 2-ring, 6.42 quadratic; the 1D reference 4.31)
depth:
  run: {time: {t_end: 10.0, furrow_stop: 0.1, save_every: 100}}
  regularisations: [none, isotropic, umbrella-flips, isotropic-flips-flow0.3]
  fits: [{degree: 2, rings: 1}, {degree: 4, rings: 2}]
  grid:
    - {resolution: [642], dt: [2.0e-3], integrator: [explicit-euler]}
    - {resolution: [2562], dt: [5.0e-4], integrator: [explicit-euler]}
    - {resolution: [642, 2562], dt: [1.0e-2], integrator: [bdf2, linearly-implicit]}

# The issue-10 scaling study: exponents from 2562 to 40962 nodes, peak memory at 40962.
scaling: {sizes: [162, 642, 2562, 10242, 40962], steps: 10, repeats: 3}

figures:
  meridians: {eta_b_ratio: 1.0, zeta_hat: 9.0, times: [0.0, 0.5, 1.0, 2.0]}
  dpi: 200

renders: {enabled: true, eta_b_ratio: 1.0, zeta_hat: 9.0, times: [0.0, 0.5, 1.0, 2.0], fps: 10}

resources:
  light: {mem_mb: 2000, runtime: 20}
  solve: {mem_mb: 8000, runtime: 60}
  simulate: {mem_mb: 8000, runtime: 720}
