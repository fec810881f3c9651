"""The fit's statistics over noise seeds: do the reported intervals and standard errors hold?

    python benchmarks/fit_coverage.py              # 20 seeds, about 10 min on 2 cores
    python benchmarks/fit_coverage.py --seeds 5

The measured car is data/knc/multilink_front/true_config.toml (configs/multilink_front.toml
with the changes of data/knc/make_multilink_front.py); its tests (knc.toml) without noise are
the model at the true parameters. Each seed adds Gaussian noise of each channel's stated sigma
and fits configs/multilink_front.toml's [fit] from its design values. Reported, per parameter:

- coverage: the fraction of seeds whose 95 % interval holds the true value (the issue asks
  >= 90 % over all parameters and seeds);
- the mean reported standard error against the standard deviation of the fitted values over
  the seeds (their ratio should lie within 1/1.5 .. 1.5);
- the bias of the mean fitted value, in standard errors;

and the time per Levenberg-Marquardt iteration (after the first compile). Writes
benchmarks/results/fit-coverage-<date>.json.
"""

from __future__ import annotations

import argparse
import datetime
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)

    import jax

    jax.config.update("jax_enable_x64", True)
    import jax.numpy as jnp
    import numpy as np

    from jaxsusp._fit import Fitter, _evaluate, analyse, load_fit
    from test_fit import CONFIG, DATA, true_values

    t0 = time.perf_counter()
    cfg, design, kc, problem, settings = load_fit(CONFIG, DATA)
    truth = true_values(design)
    _, aux = _evaluate(problem, design.to_z(jnp.asarray(truth)))
    clean = [np.asarray(v) for v in aux["values"]]
    sig = [1.0 / float(w) for w in problem.inv_sigma]
    print(f"set up and compiled the model's sweeps in {time.perf_counter() - t0:.0f} s", flush=True)
    xs, ses, inside, per_iter, iters = [], [], [], [], []
    for seed in range(args.seeds):
        rng = np.random.default_rng(1000 + seed)
        prob = problem.with_data([c + rng.normal(0.0, s, c.shape) for c, s in zip(clean, sig)])
        t1 = time.perf_counter()
        f = Fitter(prob, settings)
        st = f.run(f.start())
        t_run = time.perf_counter() - t1
        done = f.finish(st)
        a = analyse(prob, settings, done, st["initial"]["aux"]["values"])
        xs.append(a.x)
        ses.append(a.se)
        ok = (a.lo95 <= truth) & (truth <= a.hi95)
        inside.append(ok)
        if seed > 0:  # the first fit's time includes compiling the step
            per_iter.append(t_run / max(st["iteration"], 1))
        iters.append(st["iteration"])
        print(
            f"seed {seed:2d}: {st['status']}, {st['iteration']} iterations, "
            f"chi2/dof {a.chi2 / a.dof:.3f}, inside {int(ok.sum())}/{len(ok)}, {t_run:.1f} s",
            flush=True,
        )
    xs, ses, inside = np.array(xs), np.array(ses), np.array(inside)
    spread = xs.std(axis=0, ddof=1)
    mean_se = ses.mean(axis=0)
    rows = []
    print(
        f"\n{'parameter':34s} {'true':>10s} {'mean fit':>10s} {'mean se':>9s} "
        f"{'spread':>9s} {'se/spread':>9s} {'coverage':>8s}"
    )
    for i, n in enumerate(a.names):
        r = {
            "parameter": n,
            "true": float(truth[i]),
            "mean_fitted": float(xs[:, i].mean()),
            "mean_std_error": float(mean_se[i]),
            "spread": float(spread[i]),
            "se_over_spread": float(mean_se[i] / spread[i]),
            "bias_in_se": float((xs[:, i].mean() - truth[i]) / mean_se[i]),
            "coverage": float(inside[:, i].mean()),
        }
        rows.append(r)
        print(
            f"{n:34s} {r['true']:10.5g} {r['mean_fitted']:10.5g} {r['mean_std_error']:9.3g} "
            f"{r['spread']:9.3g} {r['se_over_spread']:9.3f} {r['coverage']:8.2f}"
        )
    total = float(inside.mean())
    ratios = np.array([r["se_over_spread"] for r in rows])
    print(
        f"\ncoverage over all parameters and seeds: {100 * total:.1f} % (target >= 90 %); "
        f"se / spread from {ratios.min():.2f} to {ratios.max():.2f} (target 0.67 .. 1.5); "
        f"{np.median(per_iter) if per_iter else float('nan'):.2f} s per iteration "
        f"(median over seeds 1..), {np.mean(iters):.1f} iterations per fit"
    )
    out = args.json or ROOT / "benchmarks" / "results" / (
        f"fit-coverage-{datetime.datetime.now():%Y%m%d-%H%M%S}.json"
    )
    out.write_text(
        json.dumps(
            {
                "seeds": args.seeds,
                "coverage": total,
                "parameters": rows,
                "seconds_per_iteration": float(np.median(per_iter)) if per_iter else None,
                "iterations": iters,
            },
            indent=2,
        )
        + "\n"
    )
    print(f"wrote {out}")
    ok = total >= 0.9 and np.all((ratios > 1 / 1.5) & (ratios < 1.5))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
