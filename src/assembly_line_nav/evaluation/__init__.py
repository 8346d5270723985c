"""Evaluations of experiment logs, one module per kind (``experiment.evaluation`` in a scenario).

Each module provides::

    evaluate(log, scenario) -> dict          # metrics of one run (JSON-serialisable numbers)
    plot(logs, scenario, world, out_dir) -> list of PNG paths
                                             # logs: {"compensated": log, "nominal": log}
    TARGET_KEYS                              # metric names a scenario's targets may bound

``log`` is an :class:`assembly_line_nav.evaluation.run_log.RunLog`.
"""
