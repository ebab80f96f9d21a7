"""The Snakemake adapter: the workflow's config check at its entry (:mod:`.entry`), the
one stage script's arguments, log and threads (:mod:`.rule_log`), and the recovery of a
killed run's lock (:mod:`.snakemake_lock`). A front end beside the command line and the
Python API: it calls the stages, and no layer below imports it."""
