# The one software environment of every rule: the pinned lock and the package itself.
# Used with `snakemake --sdm conda ...`; `make paper` runs in .venv instead, which
# `make` builds from the same lock.
#
# The pip paths are relative to the folder of the environment file conda reads: this
# one (workflow/envs/) or Snakemake's copy of it in .snakemake/conda/; both sit two
# levels below the repository root, so `../..` is the root either way (keep the
# default --conda-prefix). Snakemake hashes this file only: after changing
# requirements.lock, delete .snakemake/conda/ so the environment is rebuilt.
channels:
  - conda-forge
  - nodefaults
dependencies:
  - python=3.11
  - pip
  - pip:
      - -r ../../requirements.lock
      - -e ../..
