"""``python -m agents.export SRC DST``: the actor of a policy trained with the asymmetric critic
(:mod:`agents.asymmetric`) written as a plain stable-baselines3 policy, as the shipped one is."""

from __future__ import annotations


def save_actor(src, dst) -> None:
    """Write the actor of a model trained with the asymmetric critic as a plain policy:
    ``DST.zip`` (SB3 PPO, ``MlpPolicy``), ``DST.vecnormalize.pkl`` (its observation statistics,
    when ``src`` has them) and ``DST.residual.json`` (the residual policy's base, scale and
    offset, without ``privileged``).

    Args:
        src: The model zip (its statistics and ``residual.json`` found as the loader finds
            them).
        dst: Path of the output without suffix (e.g. ``agents/ppo_residual/Pour-v1``).

    Raises:
        ValueError: if ``src`` was not trained with the asymmetric critic.
    """
    import json
    from pathlib import Path

    from agents.asymmetric import export_actor, is_asymmetric
    from agents.loader import _residual_kwargs, load_model

    model, vecnorm, model_path = load_model(src)
    if not is_asymmetric(model):
        raise ValueError(f"{model_path} was not trained with the asymmetric critic")
    plain, cut = export_actor(model, vecnorm)
    dst = Path(dst)
    dst.parent.mkdir(parents=True, exist_ok=True)
    plain.save(dst.with_suffix(".zip"))
    if cut is not None:
        cut.save(str(dst.with_suffix(".vecnormalize.pkl")))
    kw = {k: v for k, v in _residual_kwargs(model_path).items() if k != "privileged"}
    dst.with_suffix(".residual.json").write_text(json.dumps(kw, sort_keys=True) + "\n")


def main(argv=None) -> int:
    """``python -m agents.export SRC DST``: :func:`save_actor`."""
    import argparse

    ap = argparse.ArgumentParser(
        prog="python -m agents.export",
        description="write the actor of a policy trained with the asymmetric critic as a "
        "plain SB3 policy (DST.zip, DST.vecnormalize.pkl, DST.residual.json)",
    )
    ap.add_argument("src", help="model zip of a run with policy agents.asymmetric.AsymmetricPolicy")
    ap.add_argument("dst", help="output path without suffix, e.g. agents/ppo_residual/Pour-v1")
    args = ap.parse_args(argv)
    try:
        save_actor(args.src, args.dst)
    except (ValueError, FileNotFoundError) as err:
        print(f"error: {err}")
        return 2
    print(f"wrote {args.dst}.zip")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
