"""One cell of the stability map: `cortex stability RUN.yaml -o CELL.nc --set ...` (rule stability_cell)."""
import sys

sys.stdout = sys.stderr = open(snakemake.log[0], "w", buffering=1)  # noqa: F821 (snakemake object)

from cortex.cli import main

p = snakemake.params  # noqa: F821
b = p.bisection
args = ["stability", snakemake.input.config, "-o", snakemake.output[0], "--set", *p.overrides,  # noqa: F821
        "--t-end", repr(float(p.t_end)), "--rtol", repr(float(b["rtol"])), "--growth", repr(float(b["growth"])),
        "--max-trials", str(int(b["max_trials"])), "--min-steps", str(int(b["min_steps"])),
        "--divergence", repr(float(b["divergence"]))]
if not b["linear"] or snakemake.wildcards.model != "3d":  # noqa: F821 (the estimate is of the 3D model)
    args.append("--no-linear")
print("cortex", " ".join(args))
code = main(args)
if code:
    raise SystemExit(f"cortex stability exited with status {code}")
