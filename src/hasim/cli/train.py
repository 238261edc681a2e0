"""``hasim train``: train a level-k pilot policy (2D: JSJ tables; 3D: hasim.training.train3d).

Train your own level-1 and level-2 pilots into a directory (level 2 trains against the
level-1 policy just written there) and fly them with ``--policy-dir``::

    hasim train --framework 2d --level 1 --out my_policies && \\
    hasim train --framework 2d --level 2 --out my_policies
    hasim encounter --angle 90 --pilot level1 --policy-dir my_policies

(In a development checkout, ``--out src/hasim/data/policies`` replaces the shipped ones.)

Regenerate all twelve shipped 2D policies (levels 1 and 2, at the default reward and at the
reward ratios r = 1, 3, 10, 30, 100 of thesis Fig. 2.11-2.12; each level 2 trains against the
level 1 of its variant just written to the same directory; resumable: policies already
trained with the current settings are kept, an interrupted one continues from its
checkpoint)::

    hasim train --framework 2d --shipped --out src/hasim/data/policies

One policy: ``hasim train --framework 2d --level 1 [--reward-ratio R] --out DIR`` writes
``DIR/2d_level1.npz/.json`` (``DIR/2d_level1_rR...`` at a reward ratio).

Progress is printed every few iterations; Ctrl-C finishes the current iteration, writes
``OUT/2d_level{k}.checkpoint.npz/.json`` and stops; ``--resume`` continues it and ends with the
same policy as an uninterrupted run.
"""

from __future__ import annotations

import importlib
from dataclasses import replace

from . import UsageError
from ._common import add_clear_of_conflict, add_toward_traffic
from .argtypes import finite_float, positive_float, positive_int, seed, share

FRAMEWORKS = ("2d", "3d")


def register(sub) -> None:
    p = sub.add_parser(
        "train",
        help="train a level-k pilot policy",
        description=__doc__,
        formatter_class=__import__("argparse").RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--framework",
        choices=FRAMEWORKS,
        default="2d",
        help="2d: JSJ policy tables (numpy); 3d: NFQ networks (needs PyTorch, the nfq extra)",
    )
    p.add_argument(
        "--level",
        type=int,
        choices=[1, 2],
        default=None,
        help="level to train: 1 against level-0, 2 against level-1 (no default: required "
        "unless --shipped)",
    )
    p.add_argument(
        "--shipped",
        action="store_true",
        help="2D: (re)train all twelve shipped policies in order (levels 1-2, default r and "
        "r = 1, 3, 10, 30, 100), keeping those already up to date",
    )
    p.add_argument(
        "--out",
        default="policies",
        metavar="DIR",
        help="output directory of the policy and checkpoints (default: policies)",
    )
    p.add_argument(
        "--resume", action="store_true", help="continue the checkpoint in DIR (its config is used)"
    )
    p.add_argument(
        "--max-iterations",
        type=int,
        default=None,
        metavar="N",
        help="iteration budget (2D default 1200)",
    )
    p.add_argument(
        "--episodes-per-iteration",
        type=int,
        default=None,
        metavar="J",
        help="training episodes per policy improvement (2D default 500)",
    )
    p.add_argument(
        "--crowded-episodes",
        type=int,
        default=None,
        metavar="N",
        help="2D: crowded-airspace episodes per iteration (default 4)",
    )
    p.add_argument(
        "--reward-ratio",
        type=finite_float,
        default=None,
        metavar="R",
        help="2D: scale the safety weights w1..w3 so that r = (w1+w2+w3)/(w4+w5+w6) "
        "= R [-] (the sensitivity studies of thesis Fig. 2.11-2.12; default: the reward's "
        "own weights, r = 31.7); the policy is DIR/2d_level{k}_r{R}",
    )
    p.add_argument(
        "--select-by",
        choices=[  # hasim.training.config3d.SELECT_BY (not imported here: it imports torch)
            "validation_reward",
            "crowd_reward",
            "crowd_back_share",
            "crowd_safe_back_share",
        ],
        default=None,
        help="3D: which evaluated network is written (default validation_reward: the best "
        "single-encounter validation reward; crowd_*: flown in the 3D airspaces of scenario "
        "seeds 5-8 at each evaluation; crowd_safe_back_share: the best return there among "
        "the networks no less safe there than the validation's best; see docs/training-3d.md)",
    )
    p.add_argument(
        "--follow-on",
        type=share,
        default=None,
        metavar="P",
        help="3D: share of training episodes with a second level-(k-1) intruder that meets the "
        "trainee 15-120 s after the first encounter, while it is still off its trajectory "
        "(default 0: single encounters, as the thesis; see docs/training-3d.md)",
    )
    p.add_argument(
        "--phi-v-reference",
        choices=["flight_path", "horizontal"],  # hasim.observation.observe3d.PHI_V_REFERENCES
        default=None,
        help="3D: what the observation's phi_V (the intruder's elevation) is measured from: "
        "the own flight path (default, as the shipped networks) or the horizontal plane",
    )
    add_clear_of_conflict(p, "3D: ")
    add_toward_traffic(
        p,
        "3D: ",
        help="whether the trainee follows the pilots' 'level off toward traffic' procedure "
        "in training (level_off), as the pilots fly it, or its network's choice stands "
        "(network, the default: every network trained before; see docs/training-3d.md)",
    )
    p.add_argument(
        "--altitude-offset-class",
        type=positive_float,
        default=None,
        metavar="FT",
        help="3D: a 12th observation number, whether the aircraft is more than FT above (+1) "
        "or below (-1) its ideal trajectory's altitude (default: none, the thesis's 11 numbers; "
        "see docs/training-3d.md)",
    )
    p.add_argument(
        "--path-growth",
        type=positive_float,
        default=None,
        metavar="FT",
        help="3D: the reward's vertical path term grows with the distance from the trajectory's "
        "altitude, 1/2 x (1 + distance / FT) (default: a flag, 1/2 however far off)",
    )
    p.add_argument(
        "--crowd-airspaces",
        type=positive_int,
        default=None,
        metavar="N",
        help="3D: each iteration also flies one 10-min training episode in a crowded Swiss "
        "airspace (seeds 9 .. 8+N in turn; 30%% of its manned aircraft are trainees, the "
        "others level k-1); default: single encounters only, as the thesis",
    )
    p.add_argument("--seed", type=seed, default=0, help="seed of the training encounters")
    p.add_argument(
        "--opponent",
        metavar="PATH",
        help="level-(k-1) policy (PATH.npz/.json; default: DIR's, else shipped)",
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help="a seconds-long smoke-test budget (not a usable policy)",
    )
    p.set_defaults(func=run)


def _positive(name: str, v: int | None) -> None:
    if v is not None and v < 1:
        raise UsageError(f"{name} must be >= 1; got {v}")


SHIPPED_RATIOS = (None, 1.0, 3.0, 10.0, 30.0, 100.0)
"""The shipped 2D variants: the default reward, then the r values of thesis Fig. 2.11-2.12."""


def run(args) -> int:
    _positive("--max-iterations", args.max_iterations)
    _positive("--episodes-per-iteration", args.episodes_per_iteration)
    if args.shipped:
        if args.framework != "2d" or args.level is not None or args.reward_ratio is not None:
            raise UsageError(
                "--shipped trains every 2D level and ratio: drop --level/--reward-ratio"
            )
        return _run_shipped_2d(args)
    if args.level is None:
        raise UsageError("--level is required (or --shipped for all shipped 2D policies)")
    if args.framework == "3d":
        return _run_3d(args)
    return _run_2d(args)


def _up_to_date(stem, cfg, opponent_npz) -> bool:
    """A policy exists at ``stem`` trained with ``cfg`` (and, for level 2, against the
    current ``opponent_npz``)."""
    import json

    from ..io.npz_pair import pair_paths
    from ..training.runner import sha256

    npz, js = pair_paths(stem)
    if not (npz.is_file() and js.is_file()):
        return False
    meta = json.loads(js.read_text())
    same = json.dumps(meta.get("config"), sort_keys=True) == json.dumps(
        json.loads(json.dumps(cfg.to_dict())), sort_keys=True
    )
    if opponent_npz is not None:
        same &= (meta.get("opponent") or {}).get("sha256") == sha256(opponent_npz)
    return same


def _run_shipped_2d(args) -> int:
    from pathlib import Path

    from ..training.train2d import (
        Train2DConfig,
        checkpoint_stem,
        policy_stem,
        ratio_suffix,
        train_2d,
    )

    out = Path(args.out)
    for ratio in SHIPPED_RATIOS:
        suffix = ratio_suffix(ratio)
        for level in (1, 2):
            cfg = Train2DConfig(level=level, seed=args.seed)
            if ratio is not None:
                cfg = replace(cfg, reward=cfg.reward.scaled_to_ratio(ratio))
            if args.max_iterations is not None:
                cfg = replace(cfg, jsj=replace(cfg.jsj, max_iterations=args.max_iterations))
            stem = policy_stem(out, level, suffix)
            opp = out / f"2d_level1{suffix}.npz" if level == 2 else None
            if _up_to_date(stem, cfg, opp):
                print(f"hasim train: {stem}.npz is up to date")
                continue
            ck = checkpoint_stem(out, level, suffix)
            resume = ck.with_name(ck.name + ".json").is_file()
            res = train_2d(cfg, out, resume=resume, suffix=suffix)
            if res.interrupted:
                return 130
    return 0


def _run_2d(args) -> int:
    from ..training.train2d import Train2DConfig, quick_config, ratio_suffix, train_2d

    cfg = (
        quick_config(args.level, args.seed)
        if args.quick
        else Train2DConfig(level=args.level, seed=args.seed)
    )
    if args.episodes_per_iteration is not None:
        cfg = replace(cfg, jsj=replace(cfg.jsj, episodes_per_iteration=args.episodes_per_iteration))
    if args.reward_ratio is not None:
        if not args.reward_ratio > 0:
            raise UsageError(f"--reward-ratio must be > 0; got {args.reward_ratio}")
        cfg = replace(cfg, reward=cfg.reward.scaled_to_ratio(args.reward_ratio))
    if getattr(args, "select_by", None) is not None:
        raise UsageError("--select-by is 3D only (the 2D trainer writes its last policy)")
    if getattr(args, "follow_on", None) is not None:
        raise UsageError("--follow-on is 3D only")
    for name in ("phi_v_reference", "altitude_offset_class", "path_growth", "crowd_airspaces",
                 "clear_of_conflict", "toward_traffic"):  # fmt: skip
        if getattr(args, name, None) is not None:
            raise UsageError(f"--{name.replace('_', '-')} is 3D only")
    if args.crowded_episodes is not None:
        if args.crowded_episodes < 0:
            raise UsageError(f"--crowded-episodes must be >= 0; got {args.crowded_episodes}")
        cfg = replace(cfg, scenarios=replace(cfg.scenarios, crowded_episodes=args.crowded_episodes))
    if args.resume and (
        args.episodes_per_iteration is not None or args.quick or args.crowded_episodes is not None
    ):
        print(
            "hasim train: note: --resume uses the checkpoint's config; "
            "--episodes-per-iteration/--crowded-episodes/--quick are ignored"
        )
    out = train_2d(
        cfg,
        args.out,
        resume=args.resume,
        opponent=args.opponent,
        max_iterations=args.max_iterations,
        suffix=ratio_suffix(args.reward_ratio),
    )
    return 130 if out.interrupted else 0


def _run_3d(args) -> int:
    """Delegate to ``hasim.training.train3d.run_cli(args)`` (needs PyTorch)."""
    from ..extras import MissingExtra

    name = "hasim.training.train3d"
    try:
        mod = importlib.import_module(name)
    except ModuleNotFoundError as e:
        if e.name == "torch":
            raise MissingExtra(
                '3D training needs PyTorch: pip install "hasim[nfq]" (it trains the NFQ '
                "networks; simulating with trained pilots never needs it)"
            ) from None
        if e.name != name:
            raise
        raise UsageError(
            f"3D training is not available in this version ({name} is missing); use --framework 2d"
        ) from None
    if not hasattr(mod, "run_cli"):
        raise UsageError(f"{name} has no run_cli(args) entry point")
    return int(mod.run_cli(args) or 0)
