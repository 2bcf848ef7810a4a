"""The ``pour-gym`` commands: what drives the stages (bench, static, evaluate, record, fits,
tuning, training). No stage imports this package."""
