# Software environment of every rule (`snakemake --sdm conda`): the project
# itself, whose pyproject.toml pins dolfinx (dolfinx-solver-real: PETSc,
# SLEPc, MUMPS, MPI), Snakemake and the analysis stack. Without --sdm conda
# the rules run in the environment Snakemake runs in (make setup).
channels:
  - conda-forge
dependencies:
  - python>=3.12
  - pip
  - pip:
      - --editable ../..
