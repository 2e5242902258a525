# The seconds-long sweep of CI (tests/test_pipeline_e2e.py): every rule runs once or a few
# times on the smallest meshes. `snakemake -j2 --configfile .test/config.yaml`
validation:
  sizes: [42, 162]
  methods: [collocation]
  modes: [fixed, deformable]
  eta_b_ratios: [1.0]
  fits: [{degree: 2, rings: 1}]
  reference_neighbours: [0]
  seed: 1
  eta_cb: 0.0

reference_neighbour:
  sizes: [42]
  methods: [collocation]
  modes: [fixed]
  eta_b_ratios: [1.0]
  fits: [{degree: 2, rings: 1}]
  reference_neighbours: [0, 1]
  seed: 1
  eta_cb: 0.0

run:
  scene: furrow
  physics: {eta_s: 1.0, eta_b: 1.0, eta_cb: 1.0e-6, friction: 0.0, shear_rate: 0.0}
  active: {zeta0: 1.0, zeta_hat: 9.0, sigma: 10.0, p: 2.0}
  time: {integrator: explicit-euler, dt: 5.0e-3, t_end: 0.04, furrow_stop: 0.3, save_every: 2}
  solver: {method: collocation, fit_degree: 2, fit_rings: 1}
  output: {checkpoint_every: 0, compression: false}

furrow:
  run: {}
  grid:
    - {model: 3d, resolution: [162], eta_b_ratio: [1.0], zeta_hat: [3.0, 9.0], dt: [5.0e-3],
       integrator: [explicit-euler]}
    - {model: axisymmetric, resolution: [40], eta_b_ratio: [1.0], zeta_hat: [3.0, 9.0],
       dt: [5.0e-3], integrator: [explicit-euler]}

accuracy:
  run: {}
  time: 0.04
  eta_b_ratio: 1.0
  zeta_hat: 9.0
  reference: {model: axisymmetric, resolution: 40, dt: 2.5e-3, integrator: explicit-euler}
  grid:
    - {model: 3d, resolution: [162], dt: [5.0e-3], integrator: [explicit-euler]}
    - {model: axisymmetric, resolution: [40], dt: [5.0e-3], integrator: [explicit-euler]}

stability:
  run: {time: {t_end: 0.1}}
  bisection: {rtol: 0.5, growth: 4.0, max_trials: 4, min_steps: 4, divergence: 2.0,
              linear: true}
  grid:
    - {model: 3d, resolution: [162], eta_cb: [1.0e-6], dt: [5.0e-3], integrator: [explicit-euler]}

viscosity_ratio:
  sizes: [42]
  methods: [collocation]
  modes: [fixed, deformable]
  eta_b_ratios: [1.0, 1000.0]
  fits: [{degree: 2, rings: 1}]
  reference_neighbours: [0]
  seed: 1
  eta_cb: 0.0

depth:
  run: {time: {t_end: 0.04, furrow_stop: 0.1, save_every: 2}}
  regularisations: [none, isotropic, isotropic-flips-flow0.3]
  grid:
    - {resolution: [162], dt: [1.0e-2], integrator: [bdf2]}

scaling: {sizes: [42, 162], steps: 2, repeats: 1}

figures:
  meridians: {eta_b_ratio: 1.0, zeta_hat: 9.0, times: [0.0, 0.04]}
  dpi: 80

renders: {enabled: true, eta_b_ratio: 1.0, zeta_hat: 9.0, times: [0.0, 0.04], fps: 5}

resources:
  light: {mem_mb: 1000, runtime: 5}
  solve: {mem_mb: 1000, runtime: 5}
  simulate: {mem_mb: 2000, runtime: 10}
