$schema: "https://json-schema.org/draft/2020-12/schema"
title: LCE parameter-study workflow configuration
description: >-
  Workflow configuration (config/config.yaml, config/paper.yaml; every key is
  described in config/README.md). A config file given with --configfile is the
  whole study.
type: object
additionalProperties: false
required: [results, ranks, voltage_points, figures]
# a study has sweeps, convergence studies, comparisons, or any of them together
anyOf:
  - required: [sweeps]
  - required: [convergence]
  - required: [comparisons]
properties:
  results:
    type: string
    description: output root directory
  ranks:
    type: integer
    minimum: 1
    maximum: 1024
    description: MPI ranks per simulation
  voltage_points:
    type: integer
    minimum: 2
    maximum: 100000
    description: points of the common load axis
  sweeps:
    type: object
    description: sweep name → sweep
    minProperties: 1
    additionalProperties:
      type: object
      description: "a sweep: a case file, fixed overrides and swept axes"
      additionalProperties: false
      required: [case]
      properties:
        case:
          type: string
          pattern: "\\.ya?ml$"
          description: case file
        set:
          type: object
          description: "fixed overrides, section.key: value"
          default: {}
        grid:
          type: object
          description: "swept axes, section.key: [values]"
          default: {}
          additionalProperties:
            type: array
            description: values of one axis
            minItems: 1
  figures:
    type: object
    description: figure name → figure
    additionalProperties:
      type: object
      description: a figure drawn from sweep datasets
      additionalProperties: false
      required: [kind, sweeps]
      properties:
        kind:
          type: string
          enum: [voltage_response, stress_stretch, mode_map, eigenvalue_paths, growth_rates, seeded_modes, visible_voltage, seeded_mode_map, mode_amplitudes, visible_mode_map, seed_response]
          description: what is drawn
        sweeps:
          type: array
          items: {type: string}
          minItems: 1
          description: the sweeps it draws
        responses:
          type: array
          items:
            type: string
            enum: [lambda1, theta, principal_stretch, tip_rotation, midline_amplitude]
          description: panels of a voltage_response figure
          default: [theta, lambda1]
        title:
          type: string
          description: figure title
          default: ""
  snapshots:
    type: object
    description: panel figure name → deformed shapes of one run
    default: {}
    additionalProperties:
      type: object
      description: snapshot panels of one run
      additionalProperties: false
      required: [sweep, run]
      properties:
        sweep:
          type: string
          description: the sweep of the run
        run:
          type: string
          description: the run id
        loads:
          type: array
          items: {type: number}
          description: "loads of the panels [kV] (default: evenly spread over the run)"
        title:
          type: string
          description: figure title
          default: ""
  comparisons:
    type: object
    description: "curve comparisons (workflow/rules/comparison.smk): name -> comparison"
    minProperties: 1
    additionalProperties:
      type: object
      additionalProperties: false
      required: [case, runs, reference, curves, up_to]
      properties:
        case: {type: string, pattern: "\\.ya?ml$", description: case file of every run}
        set: {type: object, default: {}, description: "fixed overrides, section.key: value, for every run"}
        runs:
          type: object
          minProperties: 2
          propertyNames: {pattern: "^[A-Za-z0-9_.-]+$"}
          additionalProperties:
            type: object
            description: "overrides of one run, section.key: value ({}: the case with `set` only)"
          description: "label -> overrides; labels name the rows of the table (letters, digits, _ . -)"
        reference:
          type: string
          description: label of the run the others are measured against
        curves:
          type: array
          minItems: 1
          items: {type: string, enum: [lambda1, theta, principal_stretch, tip_rotation, engineering_stress, midline_amplitude]}
          description: history variables to compare
        up_to:
          type: array
          minItems: 1
          items: {type: number, exclusiveMinimum: 0}
          description: "loads up to which the curves are compared [kV; the stretch for a mechanical case]"
        localisation_ratio:
          type: number
          exclusiveMinimum: 0
          maximum: 1
          default: 0.95
          description: "ρ (det F at a point / its cell's mean) below which a run counts as localised"
  regression:
    type: object
    additionalProperties: false
    required: [reference, tolerances]
    description: "regression of the threshold table (snakemake regress)"
    properties:
      reference:
        type: string
        pattern: "\\.csv$"
        description: reference threshold table
      ignore:
        type: array
        items: {type: string}
        description: columns that are neither key nor threshold
        default: []
      tolerances:
        type: object
        description: "per threshold column: exact, or {abs, rel} with |new - ref| <= abs + rel |ref|"
        additionalProperties:
          description: "tolerance of one threshold column: exact, or {abs, rel}"
          oneOf:
            - {const: exact}
            - type: object
              additionalProperties: false
              minProperties: 1
              properties:
                abs:
                  type: number
                  minimum: 0
                  description: "in the threshold's unit"
                  default: 0
                rel:
                  type: number
                  minimum: 0
                  description: fraction of the reference value
                  default: 0
  convergence:
    type: object
    description: "convergence studies (workflow/rules/convergence.smk): study name -> study"
    minProperties: 1
    additionalProperties:
      type: object
      additionalProperties: false
      required: [case, levels, thresholds]
      properties:
        case: {type: string, pattern: "\\.ya?ml$", description: case file of every level}
        set: {type: object, default: {}, description: "fixed overrides, section.key: value, for every level"}
        levels:
          type: array
          minItems: 2
          items: {type: object, description: "overrides of one level, section.key: value"}
          description: "refinement levels, coarse to fine (three or more give the observed order)"
        thresholds:
          type: array
          minItems: 1
          items: {type: string, pattern: "^[A-Za-z0-9_]+(\\[[0-9]+\\])?$", description: a threshold-table column}
          description: "threshold-table columns to follow, e.g. freedericksz_mid_kV, rotation_reversals_kV[0], collapse_kV"
        measure:
          type: string
          enum: [auto, h, dt]
          default: auto
          description: "refinement measure: h (mean cell size), dt (time step); auto: h when the levels differ in cell size, else dt"
