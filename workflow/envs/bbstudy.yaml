# The one software environment of every rule: Python and the pinned dependencies,
# the pins of requirements/runtime.txt, the runtime lock (tests/workflow/test_module.py
# checks that they match; copy them here after `make lock`; conda's pip section takes
# no hashes). Used with `snakemake --sdm conda ...`;
# `make paper` runs in .venv instead, which `make` builds from the same lock.
#
# The package itself is not installed here: the rules run the package of the workflow's
# own source tree, which the Snakefile puts first on every job's PYTHONPATH (see
# workflow/rules/common.smk), so the environment works wherever the workflow lives (a
# checkout, or a module used from another folder), never runs a stale copy, and conda
# reads no path relative to this file. Snakemake hashes this file: a changed pin
# rebuilds the environment.
channels:
  - conda-forge
  - nodefaults
dependencies:
  - python=3.11
  - pip
  - pip:
      - alembic==1.20.1
      - annotated-types==0.8.0
      - argparse-dataclass==2.0.0
      - attrs==26.1.0
      - certifi==2026.10.19.post1
      - charset-normalizer==3.5.3
      - cloudpickle==3.1.3
      - colorlog==6.12.0
      - conda-inject==1.3.2
      - configargparse==1.10.2
      - connection-pool==0.0.3
      - contourpy==1.3.3
      - cycler==0.12.1
      - docutils==0.22.4
      - dpath==2.2.0
      - fastjsonschema==2.22.3
      - fonttools==4.69.1
      - foxglove-schemas-protobuf==0.4.0
      - gitdb==4.0.12
      - gitpython==3.2.1
      - greenlet==3.5.6
      - humanfriendly==10.1
      - idna==3.22
      - immutables==0.21
      - jinja2==3.1.6
      - joblib==1.6.0
      - jsonschema==4.26.0
      - jsonschema-specifications==2025.9.1
      - jupyter-core==5.9.1
      - kiwisolver==1.5.1
      - llvmlite==0.50.0
      - lz4==4.4.5
      - mako==1.4.3
      - markupsafe==3.0.4
      - matplotlib==3.11.2
      - mcap==1.6.0
      - mpmath==1.3.0
      - narwhals==2.31.0
      - nbformat==5.11.1
      - numba==0.68.1
      - numpy==2.4.6
      - optuna==5.1.0
      - packaging==25.0
      - pandas==3.1.2
      - pillow==13.0.0
      - platformdirs==4.14.10
      - protobuf==7.37.0
      - psutil==7.2.2
      - psycopg2-binary==2.9.13
      - pulp==3.3.2
      - pyarrow==26.0.1
      - pydantic==2.14.4
      - pydantic-core==2.50.5
      - pygments==2.21.1
      - pyparsing==3.3.3
      - python-dateutil==4.0.0
      - pyyaml==6.0.4
      - referencing==0.37.0
      - requests==2.34.2
      - rpds-py==2026.9.1
      - scikit-learn==1.9.1
      - scipy==1.17.1
      - smart-open==7.7.1
      - smmap==5.0.3
      - snakemake==9.27.1
      - snakemake-executor-plugin-cluster-generic==1.0.9
      - snakemake-executor-plugin-slurm==2.8.0
      - snakemake-executor-plugin-slurm-jobstep==0.6.1
      - snakemake-interface-common==1.23.0
      - snakemake-interface-executor-plugins==9.4.0
      - snakemake-interface-logger-plugins==2.1.0
      - snakemake-interface-report-plugins==1.3.0
      - snakemake-interface-scheduler-plugins==2.0.2
      - snakemake-interface-storage-plugins==4.4.1
      - sqlalchemy==2.0.59
      - sqlmodel==0.0.37
      - sympy==1.14.0
      - tabulate==0.10.0
      - tenacity==9.2.1
      - threadpoolctl==3.8.0
      - throttler==1.2.3
      - tqdm==4.70.1
      - traitlets==5.16.1
      - typing-extensions==4.16.0
      - typing-inspection==0.4.5
      - tzdata==2026.6
      - urllib3==2.8.0
      - wrapt==2.5.2
      - yte==1.9.4
      - zstandard==0.26.0
