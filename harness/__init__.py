"""The headless harness (``sketchdeform.harness``): replays stroke sessions (or takes any mesh
and camera), renders them flat-shaded with moderngl and compares them with references,
geometry first; a report for reviewers; a pytest plugin (``sketch_images``); a driver for a
real live window (``xdrive``). Needs the ``[render]`` extra."""
