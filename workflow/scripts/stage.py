"""The script of every rule: ``bbstudy.stages.<rule name>``, called with the rule's named
params, inputs, outputs and wildcards as keyword arguments (and the whole config as
``config`` when the params name a ``stage`` slice; see bbstudy.stages), its logging and
any traceback in the rule's log file, numba on the rule's threads, and numba's cache
warmed up first for a stage that runs the compiled kernels (bbstudy.stages.COMPILED).
Under a module's prefix (``use rule * from bbstudy as bbstudy_*``) the rule name ends
with its stage's."""

import bbstudy.stages
from bbstudy.workflow.rule_log import logged, stage_arguments, stage_name, use_threads

use_threads(snakemake.threads)  # noqa: F821 - injected by Snakemake
with logged(snakemake.log[0]):  # noqa: F821
    name = stage_name(snakemake.rule, bbstudy.stages.__all__)  # noqa: F821
    if name in bbstudy.stages.COMPILED:
        # before the stage's import, which imports the fast engine: the lock's folder is
        # numba's cache folder as the engine reads it then
        from bbstudy.stages.compiled import warm_up_numba

        warm_up_numba(groups=bbstudy.stages.kernel_groups(name, snakemake.config))  # noqa: F821
    getattr(bbstudy.stages, name)(**stage_arguments(snakemake))  # noqa: F821
