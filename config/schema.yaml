$schema: "https://json-schema.org/draft/2020-12/schema"
description: configuration of the cortex Snakemake pipeline (config/config.yaml)
type: object
properties:
  validation:
    description: the sphere validation sweep (N x method x mode x eta_b/eta_s)
    type: object
    properties:
      sizes:
        description: icosphere node counts 10*4**k + 2
        type: array
        minItems: 1
        uniqueItems: true
        items:
          type: integer
          minimum: 42
          enum: [42, 162, 642, 2562, 10242, 40962, 163842]
      methods:
        type: array
        minItems: 1
        uniqueItems: true
        items:
          type: string
          enum: [collocation, least-squares]
      modes:
        type: array
        minItems: 1
        uniqueItems: true
        items:
          type: string
          enum: [fixed, deformable]
      eta_b_ratios:
        description: bulk to shear viscosity ratios eta_b / eta_s
        type: array
        minItems: 1
        uniqueItems: true
        items:
          type: number
          exclusiveMinimum: 0
      seed:
        type: integer
        minimum: 0
        default: 1
      eta_cb:
        description: bending viscosity [eta_s R^2]
        type: number
        minimum: 0
        default: 0.0
    required: [sizes, methods, modes, eta_b_ratios]
    additionalProperties: false
required: [validation]
