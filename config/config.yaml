# Default sweep of the cortex pipeline (`snakemake -j2`); validated against config/schema.yaml.
# Override with a file of your own: --configfile my.yaml (its keys replace these; note that
# --config key=value parses nested values as strings, which the schema then rejects).

validation:
  # icosphere sizes 10*4**k + 2: convergence is fitted over these
  sizes: [162, 642, 2562]
  methods: [collocation]        # collocation | least-squares
  modes: [fixed, deformable]    # fixed (v^n = 0) | deformable (volume-conserving)
  eta_b_ratios: [0.5, 1.0, 2.0] # eta_b / eta_s
  seed: 1                       # seed of the l = 2..4 mode mixture of zeta
  eta_cb: 0.0                   # bending viscosity [eta_s R^2]
