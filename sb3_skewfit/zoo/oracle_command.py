"""``sb3_skewfit oracle``: the command line of the oracle experiment (:mod:`sb3_skewfit.oracle`).

``sb3_skewfit oracle --alpha -1 --compare 0 --iterations 40 --output out.json --png out.png``.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys

from sb3_skewfit.oracle import OracleConfig, run_alphas, write_results


def parse_args(argv: list[str]) -> tuple[OracleConfig, list[float], str | None, str | None]:
    """CLI flags -> (config, alphas, JSON path, PNG path); every OracleConfig field is a flag."""
    defaults = OracleConfig()
    parser = argparse.ArgumentParser(
        prog="sb3_skewfit oracle",
        description="The oracle 2D navigation experiment of App. C.2 (Skew-Fit without RL).",
    )
    parser.add_argument("--env", dest="env_id", default=defaults.env_id, help="gymnasium env id")
    parser.add_argument("--alpha", type=float, default=defaults.alpha, help="skew exponent <= 0 (Eq. 3)")
    parser.add_argument(
        "--compare",
        type=float,
        nargs="+",
        default=[],
        metavar="ALPHA",
        help="further alphas to run with the same seed, into the same JSON/PNG",
    )
    parser.add_argument("--output", default=None, help="JSON file for the results")
    parser.add_argument("--png", default=None, help="PNG file for the entropy curves and heatmaps")
    for f in dataclasses.fields(OracleConfig):
        if f.name in ("env_id", "alpha", "verbose", "env_kwargs"):
            continue
        flag = "--" + f.name.replace("_", "-")
        default = getattr(defaults, f.name)
        if f.name == "hidden_sizes":
            parser.add_argument(flag, type=int, nargs="+", default=default)
        elif f.name in ("buffer_capacity", "threads"):
            parser.add_argument(flag, type=_optional(int), default=default, help="an integer or 'none'")
        elif f.name == "max_weight_ratio":
            parser.add_argument(
                flag,
                type=_optional(float),
                default=default,
                help="deviation from the paper (no clipping there): truncate weights at RATIO/N",
            )
        else:
            parser.add_argument(flag, type=type(default), default=default)
    parser.add_argument(
        "--env-kwargs",
        nargs="+",
        default=[],
        metavar="KEY:VALUE",
        help="env keyword arguments as rl_zoo3's --env-kwargs, e.g. walls:serpentine noise_std:0.1",
    )
    parser.add_argument("--quiet", action="store_true", help="no line per iteration")
    args = vars(parser.parse_args(argv))
    args["env_kwargs"] = parse_env_kwargs(args["env_kwargs"])
    alphas = [args.pop("alpha"), *args.pop("compare")]
    output, png = args.pop("output"), args.pop("png")
    verbose = not args.pop("quiet")
    if args["iterations"] < 1:
        raise ValueError(f"--iterations {args['iterations']} is not allowed: use an integer >= 1")
    for a in alphas:
        OracleConfig(alpha=a, verbose=False)  # a clear error for each bad alpha before any run
    return OracleConfig(alpha=alphas[0], verbose=verbose, **args), alphas, output, png


def parse_env_kwargs(items: list[str]) -> dict:
    """``["walls:serpentine", "noise_std:0.1"]`` -> ``{"walls": "serpentine", "noise_std": 0.1}``:
    each value a Python literal where it parses as one, else the text itself."""
    import ast

    out = {}
    for item in items:
        key, sep, text = item.partition(":")
        if not sep or not key:
            raise ValueError(f"--env-kwargs takes KEY:VALUE items, got {item!r}")
        try:
            out[key] = ast.literal_eval(text)
        except (ValueError, SyntaxError):
            out[key] = text
    return out


def _optional(cast):
    def convert(text: str):
        return None if text.lower() == "none" else cast(text)

    convert.__name__ = cast.__name__
    return convert


def main(argv: list[str] | None = None) -> dict:
    """``sb3_skewfit oracle ...``: run, write the JSON / PNG, print where they went."""
    config, alphas, output, png = parse_args(list(sys.argv[1:] if argv is None else argv))
    results = run_alphas(config, alphas)
    if output:
        write_results(results, output)
        print(f"wrote {output}")
    if png:
        from sb3_skewfit.zoo.plotting import plot_results  # matplotlib only when asked for

        plot_results(results, png)
        print(f"wrote {png}")
    return results
