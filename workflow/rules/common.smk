# Shared definitions: the run folder and the config slices each stage depends on.
RUN = config["run"]
OUT = f"results/{RUN}"

# Config sections every physics stage depends on.
PHYSICS_KEYS = ("gravity", "ball", "racket", "arm", "impact", "control", "study")


def stage_config(*keys):
    """The config values a stage depends on, passed through `params:` so that changing
    one of them (and only those) reruns the stage."""
    return {key: config[key] for key in keys}
