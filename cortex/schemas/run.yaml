$schema: "https://json-schema.org/draft/2020-12/schema"
title: cortex run configuration
description: >-
  One simulation run of the cortex package (cortex.simulate, `cortex simulate CONFIG.yaml`,
  one run of the Snakemake pipeline). Every key is optional: a missing key takes the
  scene's default (cortex.scenes.SCENES[scene]["defaults"]) and otherwise the default
  written here; cortex.config.resolve returns the complete config. Units: lengths in the
  initial cell radius R, viscosities in eta_s, stresses in zeta_0, times in
  t_a = eta_s / zeta_0 (MODEL.md section 1). Closed at every level: an unknown key is an error.
type: object
additionalProperties: false
properties:
  scene:
    description: >-
      Initial condition and forcing, a named parameter set of cortex.scenes (MODEL.md section 5).
      sphere-harmonics: zeta = zeta0 + spherical-harmonic modes, one flow step;
      furrow: an equatorial Gaussian ring of active tension (cleavage furrow);
      furrow-shear: the furrow with friction and a simple shear flow, tilted axis;
      folds: several rings of active tension.
    type: string
    enum: [sphere-harmonics, furrow, furrow-shear, folds]
    default: furrow
  model:
    description: >-
      3d: the triangulated-surface shell; axisymmetric: the 1D meridian model (cortex.axisym,
      mesh.n_intervals); auto (the default): the least model that answers the run's question,
      cortex.config.choose_model, recorded by its name in the resolved config (and so hashed)
      with the reason in model_reason. The first rule that applies decides:
      (1) physics.fixed_shape true: 3d, the fixed-shape flow (the shape cannot move; the
      axisymmetric model has no fixed-shape runs);
      (2) a scene that is not axisymmetric (sphere-harmonics, furrow-shear, folds): 3d;
      (3) a config that breaks the axial or the up-down symmetry the 1D model assumes:
      physics.friction or physics.shear_rate not 0, active.modes or active.degrees given,
      active.rings not mirror-symmetric about the equator: 3d;
      (4) a key that only the 3d model reads given (x-model 3d in this schema: mesh.n_nodes,
      mesh.file, solver.method, fit_degree, fit_rings, reference_neighbour, output.float32): 3d
      (a 3D mesh, fit or node fields asked for);
      (5) a time.integrator that only one model has: that model;
      (6) otherwise axisymmetric: the furrow scene's observables (furrow radius, pole distance,
      volume, area, pressure, the meridian) are the 1D model's, in a fraction of the time.
      A key that only the other model reads (x-model) given with the choice, e.g. mesh.n_intervals
      with rule 4, is refused, not ignored. The division axis (active.axis, active.tilt) only
      orients the problem and does not decide.
    type: string
    enum: [auto, 3d, axisymmetric]
    default: auto
  model_reason:
    description: >-
      Set by cortex.config.resolve: why model has its value ("auto: ..." with the rule, or
      "given"). Recorded as the Dataset attribute model_reason and printed by
      `cortex simulate --dry-run`; not part of the config hash.
    type: [string, "null"]
    default: null
  base_dir:
    description: >-
      Folder that relative paths (mesh.file) are read from. Set by cortex.config.resolve to the
      config file's folder (the current folder for a dict); not part of the config hash.
    type: [string, "null"]
    default: null
  mesh:
    description: The initial surface (3d model) and the meridian discretisation (axisymmetric model).
    type: object
    additionalProperties: false
    properties:
      n_nodes:
        x-model: 3d  # read by this model only (model: auto, rules 4 and 6)
        description: >-
          Nodes of the initial icosphere (radius R), 10*4**k + 2. Null when mesh.file is given
          (the resolved config sets it to null then).
        type: [integer, "null"]
        enum: [42, 162, 642, 2562, 10242, 40962, 163842, null]
        default: 642
      file:
        x-model: 3d  # read by this model only (model: auto, rules 4 and 6)
        description: >-
          A closed triangulated surface to start from instead of the icosphere (any format
          cortex.mesh.read_mesh reads, e.g. .vtp, .vtk, .ply, .obj, .stl), relative to base_dir
          (the config file's folder). Null: the icosphere of n_nodes.
        type: [string, "null"]
        minLength: 1
        default: null
      n_intervals:
        x-model: axisymmetric  # read by this model only (model: auto, rules 4 and 6)
        description: Knot intervals of the half meridian of the axisymmetric model (N + 1 knots, uniform in arc length).
        type: integer
        minimum: 8
        default: 200
      regularisation:
        description: >-
          Tangential mesh regularisation of the 3d model (cortex.regularise): after every
          `every`-th step each node slides within the surface a fraction `strength` of the way to
          the weighted mean of its 1-ring and lands on its local surface fit; the active tension
          (and an integrator's history) is carried to the new points by the same fit, so it stays
          attached to the material points moving normally. Keeps the triangles of a deep furrow
          well shaped. A 3d key (the axisymmetric model re-parametrises its meridian every step):
          given, model auto picks 3d.
        type: object
        additionalProperties: false
        properties:
          method:
            description: >-
              none: nodes move along their normals only (MODEL.md section 4); laplacian: toward
              the 1-ring mean with weights that reproduce the initial mesh (the initial mesh is the
              equilibrium: nothing moves at t = 0); umbrella: toward the plain 1-ring mean;
              isotropic: half the laplacian pull plus half that of 1-ring edge springs with rest
              lengths from the node areas (drives every triangle toward isotropy: rows of nodes
              move into a deep neck).
            type: string
            enum: [none, laplacian, umbrella, isotropic]
            default: none
            x-model: 3d  # read by this model only (model: auto, rules 4 and 6)
          strength:
            description: Fraction of the way to the weighted 1-ring mean per sweep, in (0, 1].
            type: number
            exclusiveMinimum: 0
            maximum: 1
            default: 0.5
          every:
            description: >-
              One sweep after every this many steps, >= 1. The relaxation is per sweep, so the
              sweeps per unit time (1 / (every dt)) set how far the mesh departs from the normal
              motion's: keep every*dt about the same when comparing time steps (explicit Euler at
              dt = 5e-4 sweeping every step moved the 2562-node furrow-radius curve by 3.7 %,
              bdf2 at dt = 1/66 by 0.5-0.7 %).
            type: integer
            minimum: 1
            default: 1
          flips:
            description: >-
              Delaunay edge flips before every sweep (cortex.flips; Lawson's criterion, guarded
              against folds, duplicate edges and valences below 4): the connectivity changes
              (N and the face count do not), so the rows of nodes of a deep neck can rearrange.
              Needs a method other than none. The trajectory then has the faces of every saved
              frame (face_nodes_t) if any edge flipped.
            type: boolean
            default: false
            x-model: 3d
          remesh:
            description: >-
              Node-count-preserving remeshing before the flips of every sweep (cortex.remesh): each
              pass pairs edge collapses of short edges with splits of long ones (relative to the
              target length of remesh_target, threshold remesh_ratio), the freed node
              re-used at the split; the two nodes of a collapse merge, and a split node appears, on
              the local surface fit, which also carries the fields there. Guarded against folds,
              non-manifold collapses, valences outside 4..8 and bad triangles. Changes the
              connectivity (face_nodes_t like flips); needs a method other than none.
            type: boolean
            default: false
            x-model: 3d
          remesh_ratio:
            description: >-
              With remesh: an edge is short below 1/remesh_ratio and long above remesh_ratio times
              its target length (remesh_target; for the local target, l/L of a row lattice of spacing s and row spacing h is
              about 0.93 (s/h)^(+-1/2); a fresh icosphere is within 0.88-1.13). > 1.
            type: number
            exclusiveMinimum: 1
            default: 1.5
          remesh_target:
            description: >-
              With remesh, the edge lengths aimed at: curvature, lengths graded by the fitted
              curvature, c (1 + |C|^2/2)^(-1/2) with c from the node count (nodes move from the flat
              poles into a deep neck: 2562-node furrow, isotropic + flips, 252 -> 602 nodes in
              |z| < 0.1, R_f 0.227 at t = 5.89); local, the isotropic length of the node areas
              (keeps the local node density; never fired on that furrow with isotropic sweeps and
              flips).
            type: string
            enum: [local, curvature]
            default: curvature
          tangential_flow:
            description: >-
              Fraction alpha in [0, 1] of the cortex's tangential flow velocity the nodes also move
              with at every sweep (an arbitrary Lagrangian-Eulerian mesh: 0 the normal motion only,
              1 nodes carried by the flow), faded where the mesh has become coarser than the
              initial mesh anywhere (cortex.regularise.flow_drift); zeta stays attached to the
              material points moving normally (the labels are remapped as for any sweep). The flow
              into the furrow brings nodes into the neck; needs a method other than none.
              Measured (2562-node furrow, bdf2, dt = 1/66, isotropic sweeps + flips, 0.3): the
              furrow reaches R_f = 0.1 at t = 5.06 with the quartic 2-ring fit (the axisymmetric
              reference at 4.31), 6.42 with the quadratic; without it the same runs end with a
              growing mode at R_f = 0.29 (quartic) and 0.37 (quadratic). Not yet at 10242 nodes:
              0.3 and 0.15 end in the neck at R_f = 0.27 and 0.20 (quartic; the flow crowds
              4000-6000 nodes into |z| < 0.1).
            type: number
            minimum: 0
            maximum: 1
            default: 0.0
            x-model: 3d
  physics:
    description: Material parameters of the shell (units eta_s, R, t_a).
    type: object
    additionalProperties: false
    properties:
      eta_s:
        description: Shear viscosity [eta_s] (the viscosity unit; > 0).
        type: number
        exclusiveMinimum: 0
        default: 1.0
      eta_b:
        description: Bulk (area-dilation) viscosity [eta_s], > 0.
        type: number
        exclusiveMinimum: 0
        default: 1.0
      eta_cb:
        description: Bending viscosity [eta_s R^2], >= 0 (small; regularises the shape).
        type: number
        minimum: 0
        default: 1.0e-6
      friction:
        description: Friction coefficient against the surroundings [eta_s / R^2], >= 0.
        type: number
        minimum: 0
        default: 0.0
      shear_rate:
        description: Rate of the imposed simple shear flow of the surroundings [1 / t_a] (furrow-shear scene).
        type: number
        default: 0.0
      fixed_shape:
        description: Solve the flow on the fixed (non-deforming) initial shape; the shape does not move.
        type: boolean
        default: false
  active:
    description: >-
      Active tension zeta on the initial shape [zeta_0]: zeta0 plus rings
      zeta_hat exp(-sigma |s - s_ring|^p) (s: arc length from the pole along the axis, R)
      and/or spherical-harmonic modes; zeta stays attached to the nodes as they move.
    type: object
    additionalProperties: false
    properties:
      zeta0:
        description: Uniform part of the active tension [zeta_0], > 0 (it sets the time unit t_a).
        type: number
        exclusiveMinimum: 0
        default: 1.0
      zeta_hat:
        description: Amplitude of the furrow ring of active tension [zeta_0].
        type: number
        default: 9.0
      sigma:
        description: Width parameter of the ring, exp(-sigma |s - s0|^p) [R^-p], > 0.
        type: number
        exclusiveMinimum: 0
        default: 10.0
      p:
        description: Exponent of the ring profile, > 0 (2 is a Gaussian).
        type: number
        exclusiveMinimum: 0
        default: 2.0
      axis:
        description: Division axis (3 numbers, not all zero; normalised by the scene), e.g. [0, 0, 1].
        type: array
        minItems: 3
        maxItems: 3
        items: {type: number}
        default: [0.0, 0.0, 1.0]
      tilt:
        description: Tilt of the division axis away from active.axis [degrees] (furrow-shear scene).
        type: number
        minimum: -180
        maximum: 180
        default: 0.0
      modes:
        description: >-
          Spherical-harmonic modes added to zeta0, a list of [l, m, coefficient]
          (l >= 0, |m| <= l, real harmonics) [zeta_0]; null: none (sphere-harmonics scene).
        type: [array, "null"]
        items:
          type: array
          prefixItems:
            - {type: integer, minimum: 0, description: degree l}
            - {type: integer, description: "order m, |m| <= l"}
            - {type: number, description: "coefficient [zeta_0]"}
          minItems: 3
          maxItems: 3
        default: null
      seed:
        description: "Seed of random mode coefficients (sphere-harmonics scene with degrees), >= 0; null: none."
        type: [integer, "null"]
        minimum: 0
        default: null
      degrees:
        description: "Degrees l >= 1 of random modes drawn with seed; null: none."
        type: [array, "null"]
        items: {type: integer, minimum: 1}
        minItems: 1
        uniqueItems: true
        default: null
      rings:
        description: >-
          Rings of active tension (folds scene), each {position, zeta_hat, sigma, p}; zeta_hat,
          sigma and p default to the values of this section. Null: the scene's single ring.
        type: [array, "null"]
        minItems: 1
        items:
          type: object
          additionalProperties: false
          required: [position]
          properties:
            position:
              description: Polar angle of the ring from the axis [degrees], 0..180 (90 is the equator).
              type: number
              minimum: 0
              maximum: 180
            zeta_hat:
              description: Amplitude of this ring [zeta_0].
              type: number
            sigma:
              description: Width parameter of this ring [R^-p], > 0.
              type: number
              exclusiveMinimum: 0
            p:
              description: Exponent of this ring's profile, > 0.
              type: number
              exclusiveMinimum: 0
        default: null
  time:
    description: Time stepping, stop criteria and failure thresholds (times in t_a).
    type: object
    additionalProperties: false
    properties:
      integrator:
        description: >-
          Time integrator (cortex.integrators.INTEGRATORS). auto (the default): the model's own
          choice, cortex.integrators.DEFAULT_INTEGRATOR (bdf2 in 3D, rosenbrock2 in 1D: the
          cheapest to the accuracy targets of issue 7; explicit-euler for a fixed shape), recorded
          in the resolved config by its name. explicit-euler: the paper's rule,
          nodes move along their fitted normals (MODEL.md section 4), stable only for dt ~ h^2;
          linearly-implicit (first order; both models), implicit-midpoint and bdf2 (second order;
          bdf2 also damps the stiffest modes, implicit-midpoint does not and fails on fine meshes:
          with eta_cb = 0 stable only to dt = 3.9e-3 at 2562 nodes, 4.8e-4 at 10242; 3D model):
          the normal force taken at the moved shape
          and linearised (cortex.implicit, cortex.axisym.stepping), stable far beyond the explicit
          step limit; rosenbrock2 (axisymmetric model): the two-stage Rosenbrock-W scheme ROS2 on
          the same linearisation, second order, stable to dt = 0.02 on the furrow.
        type: string
        enum: [auto, explicit-euler, linearly-implicit, implicit-midpoint, bdf2, rosenbrock2]
        default: auto
      volume_correction:
        description: >-
          Linearly implicit integrators only: the volume constraint of every step keeps the
          polyhedral mesh volume at its initial value (the pressure enforces the volume of the
          step's own move, cortex.implicit.set_volume_constraint) instead of the model's
          integral of v_n dS = 0, which drifts at O(dt).
        type: boolean
        default: true
      dt:
        description: Time step [t_a], > 0 (the initial step when adaptive).
        type: number
        exclusiveMinimum: 0
        default: 1.0e-3
      t_end:
        description: Final time [t_a], > 0.
        type: number
        exclusiveMinimum: 0
        default: 5.0
      furrow_stop:
        description: Stop (status stopped, reason furrow_stop) once the furrow radius is <= this [R]; 0 disables; below the initial radius 1.
        type: number
        minimum: 0
        default: 0.3
      save_every:
        description: Save the node fields every this many steps (dimension frame; the first and last step are always saved), >= 1.
        type: integer
        minimum: 1
        default: 10
      adaptive:
        description: >-
          Adapt the step to keep the integrator's local error estimate (of order dt^2, R) below
          time.tolerance, time.dt being the first step (cortex.simulation, ADAPT_SAFETY). Available
          with explicit-euler and bdf2 (3d) and rosenbrock2 (axisymmetric).
        type: boolean
        default: false
      tolerance:
        description: Local error tolerance of an adaptive step [R], > 0.
        type: number
        exclusiveMinimum: 0
        default: 1.0e-4
      limits:
        description: >-
          Failure thresholds; exceeding one ends the run with status unstable (or failed) and
          the key as status_reason. All > 0.
        type: object
        additionalProperties: false
        properties:
          grid_mode:
            description: Largest grid-scale normal mode, max |v_n - its 1-ring mean| / max |v_n| (dimensionless).
            type: number
            exclusiveMinimum: 0
            default: 0.5
          residual:
            description: Largest relative residual of the linear solve.
            type: number
            exclusiveMinimum: 0
            default: 1.0e-6
          fit_condition:
            description: Largest condition number (normal matrix scaled to unit diagonal) of the local surface fits the nodes use, after any fallback of a fit of degree > 2 to the quadratic (cortex.fit.FALLBACK_CONDITION).
            type: number
            exclusiveMinimum: 0
            default: 1.0e+8
          triangle_quality:
            description: Smallest triangle quality (1 equilateral, 0 degenerate).
            type: number
            exclusiveMinimum: 0
            default: 0.05
          volume_drift:
            description: Largest relative change of the enclosed volume from t = 0.
            type: number
            exclusiveMinimum: 0
            default: 0.05
  solver:
    description: Discretisation and linear/BVP solver options.
    type: object
    additionalProperties: false
    properties:
      method:
        x-model: 3d  # read by this model only (model: auto, rules 4 and 6)
        description: 3d flow discretisation, collocation (square system) or least-squares.
        type: string
        enum: [collocation, least-squares]
        default: collocation
      fit_degree:
        x-model: 3d  # read by this model only (model: auto, rules 4 and 6)
        description: >-
          Degree of the local polynomial surface fit (2 is the seed's quadratic; 3 and 4 need
          fit_rings 2), or auto: the measured better buy, resolved by cortex.config.resolve (and
          hashed) as degree 4 with fit_rings 2 on every icosphere of >= 162 nodes and on mesh
          files, 2 with 1 ring on the 42-node one (not measured). The measurement (issue 10,
          cortex bench-style runs of the default bdf2 furrow, dt = 5e-3, to t = 0.5, relative
          error of R_f against REFERENCE.md, CPU seconds in the same session): quadratic 1-ring
          162 / 642 / 2562 nodes: 10.9 % 1.2 s, 6.2 % 5.4 s, 2.24 % 17.4 s; quartic 2-ring
          162 / 642 / 2562: 6.6 % 2.7 s, 2.30 % 12.7 s, 0.46 % 75 s. The quartic reaches the
          quadratic's error with 4x fewer nodes in 0.5-0.7x the time (the sphere flow of the
          accuracy-speed chart agrees); at the same N it costs 2.3x (162, 642) to 4.3x (2562).
          The default stays 2 (the seed's method, which the tests, the pipeline's time budget
          and the stability map are tuned on).
        type: [integer, string]
        enum: [auto, 2, 3, 4]
        default: 2
      fit_rings:
        x-model: 3d  # read by this model only (model: auto, rules 4 and 6)
        description: "Neighbour rings of a fit stencil (1: 1-ring, widened to the 2-ring at low valence; 2: 2-ring); set by fit_degree auto."
        type: integer
        enum: [1, 2]
        default: 1
      reference_neighbour:
        x-model: 3d  # read by this model only (model: auto, rules 4 and 6)
        description: Which ring neighbour (index modulo the valence) sets a node's local tangent frame, >= 0.
        type: integer
        minimum: 0
        default: 0
      rtol:
        x-model: axisymmetric  # read by this model only (model: auto, rules 4 and 6)
        description: Relative residual tolerance of the axisymmetric BVP solver, > 0.
        type: number
        exclusiveMinimum: 0
        default: 1.0e-4
      atol:
        x-model: axisymmetric  # read by this model only (model: auto, rules 4 and 6)
        description: Absolute residual tolerance of the axisymmetric BVP solver, > 0.
        type: number
        exclusiveMinimum: 0
        default: 1.0e-6
      max_nodes:
        x-model: axisymmetric  # read by this model only (model: auto, rules 4 and 6)
        description: Mesh-node limit of the axisymmetric BVP solver, > mesh.n_intervals.
        type: integer
        minimum: 9
        default: 5000
      bvp_method:
        x-model: axisymmetric  # read by this model only (model: auto, rules 4 and 6)
        description: >-
          Collocation solve of the axisymmetric BVP: linear (the banded Lobatto IIIA system solved
          directly, cortex.axisym.collocation; needed by the implicit integrators) or solve_bvp
          (scipy's nonlinear solver on the same discretisation, the cross-check).
        type: string
        enum: [linear, solve_bvp]
        default: linear
  output:
    description: What the NetCDF file holds and how it is written.
    type: object
    additionalProperties: false
    properties:
      checkpoint_every:
        description: "Write <output>.ckpt.nc every this many steps, >= 0 (0: no checkpoints)."
        type: integer
        minimum: 0
        default: 0
      compression:
        description: zlib-compress the variables of the NetCDF file.
        type: boolean
        default: false
      float32:
        x-model: 3d  # read by this model only (model: auto, rules 4 and 6)
        description: Store the node fields (position, velocity, normal_velocity, zeta) as float32.
        type: boolean
        default: false
      n_shape_samples:
        x-model: axisymmetric  # read by this model only (model: auto, rules 4 and 6)
        description: Samples of the full meridian (pole to pole) stored per frame by the axisymmetric model, odd, >= 3.
        type: integer
        minimum: 3
        default: 201
