"""``python -m agents.training.export SRC DST``: the actor of a policy trained with the
asymmetric critic (:mod:`agents.training.asymmetric`) written as a plain stable-baselines3
policy, as the shipped one is."""

from __future__ import annotations


def save_actor(src, dst, record=None) -> None:
    """Write the actor of a model trained with the asymmetric critic as a plain policy:
    ``DST.zip`` (SB3 PPO, ``MlpPolicy``; its ``num_timesteps`` and ``_n_updates`` kept),
    ``DST.vecnormalize.pkl`` (its observation statistics, when ``src`` has them) and, for a
    residual policy, ``DST.residual.json`` (its base, scale and offset, without
    ``privileged``).

    Args:
        src: The model zip (its statistics and ``residual.json`` found as the loader finds
            them).
        dst: Path of the output without suffix (e.g. ``agents/ppo_residual/Pour-v1``).
        record: Optional YAML file to write what ties the zip to its run: the source, the
            zip's SHA-1, its PPO updates and timesteps, the command.

    Raises:
        ValueError: if ``src`` was not trained with the asymmetric critic.
    """
    import json
    from pathlib import Path

    from agents.loader import _residual_file, _residual_kwargs, load_model
    from agents.training.asymmetric import export_actor, is_asymmetric

    model, vecnorm, model_path = load_model(src)
    if not is_asymmetric(model):
        raise ValueError(f"{model_path} was not trained with the asymmetric critic")
    plain, cut = export_actor(model, vecnorm)
    dst = Path(dst)
    dst.parent.mkdir(parents=True, exist_ok=True)
    plain.save(dst.with_suffix(".zip"))
    if cut is not None:
        cut.save(str(dst.with_suffix(".vecnormalize.pkl")))
    if record is not None:
        _write_record(Path(record), model_path, dst.with_suffix(".zip"), plain)
    if _residual_file(model_path) is None:
        return  # a plain policy: the actor on the env's observation (or its history)
    kw = {k: v for k, v in _residual_kwargs(model_path).items() if k != "privileged"}
    dst.with_suffix(".residual.json").write_text(json.dumps(kw, sort_keys=True) + "\n")


def _write_record(path, source, zip_path, model) -> None:
    import hashlib
    import sys

    import yaml

    path.parent.mkdir(parents=True, exist_ok=True)
    args = sys.argv[1:] if sys.argv and sys.argv[0].endswith("export.py") else []
    row = {
        "source": str(source),
        "zip": str(zip_path),
        "sha1": hashlib.sha1(zip_path.read_bytes()).hexdigest(),
        "n_updates": int(model._n_updates),
        "num_timesteps": int(model.num_timesteps),
        "command": " ".join(["python -m agents.training.export", *args]),
    }
    path.write_text(yaml.safe_dump(row, sort_keys=False))


def main(argv=None) -> int:
    """``python -m agents.training.export SRC DST``: :func:`save_actor`."""
    import argparse

    ap = argparse.ArgumentParser(
        prog="python -m agents.training.export",
        description="write the actor of a policy trained with the asymmetric critic as a "
        "plain SB3 policy (DST.zip, DST.vecnormalize.pkl, DST.residual.json)",
    )
    ap.add_argument(
        "src", help="model zip of a run with policy agents.training.asymmetric.AsymmetricPolicy"
    )
    ap.add_argument("dst", help="output path without suffix, e.g. agents/ppo_residual/Pour-v1")
    ap.add_argument(
        "--record", help="YAML file for the run's record: source, SHA-1, PPO updates, command"
    )
    args = ap.parse_args(argv)
    try:
        save_actor(args.src, args.dst, args.record)
    except (ValueError, FileNotFoundError) as err:
        print(f"error: {err}")
        return 2
    print(f"wrote {args.dst}.zip")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
