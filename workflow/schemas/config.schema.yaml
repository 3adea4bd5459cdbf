$schema: "http://json-schema.org/draft-07/schema#"
description: Workflow configuration (config/config.yaml, config/paper.yaml)
type: object
additionalProperties: false
required: [results, ranks, voltage_points, sweeps, figures]
properties:
  results: {type: string, description: output root directory}
  ranks: {type: integer, minimum: 1, maximum: 1024, description: MPI ranks per simulation}
  voltage_points: {type: integer, minimum: 2, maximum: 100000, description: points of the common load axis}
  sweeps:
    type: object
    minProperties: 1
    additionalProperties:
      type: object
      additionalProperties: false
      required: [case]
      properties:
        case: {type: string, pattern: "\\.ya?ml$", description: case file}
        set: {type: object, description: "fixed overrides, section.key: value"}
        grid:
          type: object
          description: "swept axes, section.key: [values]"
          additionalProperties: {type: array, minItems: 1}
  figures:
    type: object
    additionalProperties:
      type: object
      additionalProperties: false
      required: [kind, sweeps]
      properties:
        kind: {type: string, enum: [voltage_response, stress_stretch, mode_map, eigenvalue_paths]}
        sweeps: {type: array, items: {type: string}, minItems: 1}
        responses:
          type: array
          items: {type: string, enum: [lambda1, theta, principal_stretch, tip_rotation, midline_amplitude]}
        title: {type: string}
  snapshots:
    type: object
    additionalProperties:
      type: object
      additionalProperties: false
      required: [sweep, run]
      properties:
        sweep: {type: string}
        run: {type: string}
        loads: {type: array, items: {type: number}, description: "loads of the panels [kV]"}
        title: {type: string}
  regression:
    type: object
    additionalProperties: false
    required: [reference, tolerances]
    description: "regression of the threshold table (snakemake regress, lce regress)"
    properties:
      reference: {type: string, pattern: "\\.csv$", description: reference threshold table}
      ignore:
        type: array
        items: {type: string}
        description: columns that are neither key nor threshold
      tolerances:
        type: object
        description: "per threshold column: exact, or {abs, rel} with |new - ref| <= abs + rel |ref|"
        additionalProperties:
          oneOf:
            - {const: exact}
            - type: object
              additionalProperties: false
              minProperties: 1
              properties:
                abs: {type: number, minimum: 0, description: "in the threshold's unit"}
                rel: {type: number, minimum: 0, description: fraction of the reference value}
