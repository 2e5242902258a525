$schema: "https://json-schema.org/draft/2020-12/schema"
title: configuration of the cortex Snakemake pipeline
description: >-
  config/config.yaml (default sweep), config/paper.yaml (the full study), .test/config.yaml
  (CI). Closed at every level: an unknown key anywhere is refused at start-up. Run sections
  (run, <study>.run, accuracy.reference) are checked against the package's run schema
  cortex/schemas/run.yaml (one source of the run keys, enums and defaults). Defaults are
  written into config/config.yaml too; a --configfile is merged over it.
  Units: lengths in R, viscosities in eta_s, times in t_a = eta_s/zeta0.
type: object
additionalProperties: false
required: [validation, reference_neighbour, run, furrow, accuracy, stability, viscosity_ratio, depth, scaling,
  figures, renders, resources]
$defs:
  run:
    description: A (partial) run config of cortex.simulate; missing keys take the package defaults.
    $ref: "../cortex/schemas/run.yaml"
  positive_numbers:
    type: array
    minItems: 1
    uniqueItems: true
    items: {type: number, exclusiveMinimum: 0}
  nonnegative_numbers:
    type: array
    minItems: 1
    uniqueItems: true
    items: {type: number, minimum: 0}
  resolutions:
    description: >-
      3d: icosphere nodes (mesh.n_nodes, 10*4**k + 2); axisymmetric: knot intervals of the
      half meridian (mesh.n_intervals, >= 8).
    type: array
    minItems: 1
    uniqueItems: true
    items: {type: integer, minimum: 8}
  integrators:
    description: time integrators (names as in the run schema's time.integrator)
    type: array
    minItems: 1
    uniqueItems: true
    items: {$ref: "../cortex/schemas/run.yaml#/properties/time/properties/integrator"}
  model:
    $ref: "../cortex/schemas/run.yaml#/properties/model"
  fit:
    description: a local surface fit (degree 2 on the 1-ring is the seed's method)
    type: object
    additionalProperties: false
    required: [degree, rings]
    properties:
      degree: {$ref: "../cortex/schemas/run.yaml#/properties/solver/properties/fit_degree"}
      rings: {$ref: "../cortex/schemas/run.yaml#/properties/solver/properties/fit_rings"}
  sizes:
    description: icosphere node counts 10*4**k + 2
    type: array
    minItems: 1
    uniqueItems: true
    items:
      type: integer
      enum: [42, 162, 642, 2562, 10242, 40962, 163842]
  validation_grid:
    type: object
    additionalProperties: false
    required: [sizes, methods, modes, eta_b_ratios, fits]
    properties:
      sizes: {$ref: "#/$defs/sizes"}
      methods:
        type: array
        minItems: 1
        uniqueItems: true
        items: {$ref: "../cortex/schemas/run.yaml#/properties/solver/properties/method"}
      modes:
        description: "fixed: v^n = 0; deformable: volume-conserving sphere"
        type: array
        minItems: 1
        uniqueItems: true
        items: {type: string, enum: [fixed, deformable]}
      eta_b_ratios:
        description: bulk to shear viscosity ratios eta_b / eta_s
        $ref: "#/$defs/positive_numbers"
      fits:
        type: array
        minItems: 1
        items: {$ref: "#/$defs/fit"}
      reference_neighbours:
        description: which 1-ring neighbour fixes each local frame (seed Figure S1)
        type: array
        minItems: 1
        uniqueItems: true
        items: {type: integer, minimum: 0}
        default: [0]
      seed:
        description: seed of the l = 2..4 mode mixture of zeta
        type: integer
        minimum: 0
        default: 1
      eta_cb:
        description: bending viscosity [eta_s R^2]
        type: number
        minimum: 0
        default: 0.0
  grid_entry:
    description: >-
      One Cartesian product of runs; a key left out takes the value of the study's run config.
    type: object
    additionalProperties: false
    required: [model, resolution, dt]
    properties:
      model: {$ref: "#/$defs/model"}
      resolution: {$ref: "#/$defs/resolutions"}
      eta_b_ratio: {$ref: "#/$defs/positive_numbers"}
      zeta_hat: {$ref: "#/$defs/nonnegative_numbers"}
      eta_cb: {$ref: "#/$defs/nonnegative_numbers"}
      dt: {$ref: "#/$defs/positive_numbers"}
      integrator: {$ref: "#/$defs/integrators"}
  accuracy_entry:
    description: One Cartesian product of runs of the accuracy question (its physics is fixed).
    type: object
    additionalProperties: false
    required: [model, resolution, dt]
    properties:
      model: {$ref: "#/$defs/model"}
      resolution: {$ref: "#/$defs/resolutions"}
      dt: {$ref: "#/$defs/positive_numbers"}
      integrator: {$ref: "#/$defs/integrators"}
  resources:
    description: what one job of a rule may use (for a cluster scheduler)
    type: object
    additionalProperties: false
    properties:
      mem_mb: {type: integer, minimum: 100, default: 2000}
      runtime: {description: minutes, type: integer, minimum: 1, default: 30}
properties:
  validation:
    description: the sphere validation sweep (N x method x mode x eta_b/eta_s x fit x reference neighbour)
    $ref: "#/$defs/validation_grid"
  reference_neighbour:
    description: >-
      the seed's Figure S1 question: E_2 against the reference-neighbour index (a validation
      grid whose reference_neighbours are swept)
    $ref: "#/$defs/validation_grid"
  run:
    description: base run config of every simulated trajectory (the swept keys are set per run)
    $ref: "#/$defs/run"
  furrow:
    description: furrow trajectories, 3D and axisymmetric
    type: object
    additionalProperties: false
    required: [grid]
    properties:
      run: {$ref: "#/$defs/run", default: {}}
      grid:
        type: array
        minItems: 1
        items: {$ref: "#/$defs/grid_entry"}
  accuracy:
    description: >-
      accuracy against speed: the furrow radius at `time` of every run against the
      reference run, against its wall time
    type: object
    additionalProperties: false
    required: [time, eta_b_ratio, zeta_hat, reference, grid]
    properties:
      run: {$ref: "#/$defs/run", default: {}}
      time: {description: "comparison time [t_a]", type: number, exclusiveMinimum: 0}
      eta_b_ratio: {type: number, exclusiveMinimum: 0}
      zeta_hat: {type: number, minimum: 0}
      reference:
        type: object
        additionalProperties: false
        required: [model, resolution, dt]
        properties:
          model: {$ref: "#/$defs/model"}
          resolution: {type: integer, minimum: 8}
          dt: {type: number, exclusiveMinimum: 0}
          integrator: {$ref: "../cortex/schemas/run.yaml#/properties/time/properties/integrator"}
      grid:
        type: array
        minItems: 1
        items: {$ref: "#/$defs/accuracy_entry"}
  stability:
    description: >-
      the largest stable dt per (model, N, eta_cb, integrator) of the grid: one bisection job
      each (cortex stability; the grid's dt is the first trial), every trial's outcome and reason
    type: object
    additionalProperties: false
    required: [grid, bisection]
    properties:
      run: {$ref: "#/$defs/run", default: {}}
      bisection:
        type: object
        additionalProperties: false
        required: [rtol, growth, max_trials, min_steps, divergence, linear]
        properties:
          rtol: {description: "stop when dt_unstable / dt_max - 1 <= rtol", type: number, exclusiveMinimum: 0}
          growth: {description: bracket widening factor, type: number, exclusiveMinimum: 1}
          max_trials: {description: at most this many runs per cell, type: integer, minimum: 2}
          min_steps: {description: "no trial dt above t_end / min_steps", type: integer, minimum: 1}
          divergence:
            description: >-
              a completed trial whose max|v^n| exceeds divergence x that of the smallest stable dt
              is unstable (reason diverged); 0: off
            type: number
            minimum: 0
            not: {exclusiveMinimum: 0, maximum: 1}
          linear: {description: "also the linear estimate (3d cells only)", type: boolean}
      grid:
        type: array
        minItems: 1
        items: {$ref: "#/$defs/grid_entry"}
  viscosity_ratio:
    description: E_2 of the sphere validation against eta_b/eta_s (a validation grid; one figure)
    $ref: "#/$defs/validation_grid"
  depth:
    description: >-
      reachable furrow depth: one 3D furrow run per (resolution, dt, integrator) of each grid entry
      and per mesh regularisation, until it fails, reaches time.furrow_stop or t_end (cortex.depth)
    type: object
    additionalProperties: false
    required: [regularisations, fits, grid]
    properties:
      run: {$ref: "#/$defs/run", default: {}}
      regularisations:
        description: >-
          mesh regularisations of the runs, as the depth table names them: a
          mesh.regularisation.method (none is the reference of the others) with optional
          -flips (mesh.regularisation.flips) and -remesh or -remesh-curvature
          (mesh.regularisation.remesh with its local or curvature target), e.g. umbrella-flips
          (checked by cortex.depth.regularisation_settings)
        type: array
        minItems: 1
        uniqueItems: true
        items: {type: string, minLength: 1}
      fits:
        description: local surface fits of the runs (a regularised run is compared with the unregularised run of its fit)
        type: array
        minItems: 1
        items: {$ref: "#/$defs/fit"}
      grid:
        type: array
        minItems: 1
        items:
          type: object
          additionalProperties: false
          required: [resolution, dt, integrator]
          properties:
            resolution: {$ref: "#/$defs/resolutions"}
            dt: {$ref: "#/$defs/positive_numbers"}
            integrator: {$ref: "#/$defs/integrators"}
  scaling:
    description: >-
      scaling study (cortex bench scaling): per icosphere size the cold deformable flow solve, the
      warm furrow step and the peak memory; one job that takes every core while it times
    type: object
    additionalProperties: false
    required: [sizes, steps, repeats]
    properties:
      sizes: {$ref: "#/$defs/sizes"}
      steps: {description: warm furrow steps timed per size, type: integer, minimum: 1}
      repeats: {description: cold solves per size (one above 10242 nodes), type: integer, minimum: 1}
  figures:
    type: object
    additionalProperties: false
    properties:
      meridians:
        description: outlines of the furrow runs at one (eta_b/eta_s, zeta_hat) at chosen times
        type: object
        additionalProperties: false
        properties:
          eta_b_ratio: {type: number, exclusiveMinimum: 0, default: 1.0}
          zeta_hat: {type: number, minimum: 0, default: 9.0}
          times: {$ref: "#/$defs/nonnegative_numbers", default: [0.0, 0.25, 0.5]}
      dpi: {type: integer, minimum: 50, maximum: 600, default: 150}
  renders:
    description: pyvista off-screen renders and an animation of one 3D furrow run
    type: object
    additionalProperties: false
    properties:
      enabled: {type: boolean, default: true}
      eta_b_ratio: {type: number, exclusiveMinimum: 0, default: 1.0}
      zeta_hat: {type: number, minimum: 0, default: 9.0}
      times: {$ref: "#/$defs/nonnegative_numbers", default: [0.0, 0.25, 0.5]}
      fps: {type: integer, minimum: 1, maximum: 60, default: 10}
  resources:
    description: per-rule-kind resources (mem_mb, runtime in minutes)
    type: object
    additionalProperties: false
    properties:
      light: {$ref: "#/$defs/resources"}
      solve: {$ref: "#/$defs/resources"}
      simulate: {$ref: "#/$defs/resources"}
