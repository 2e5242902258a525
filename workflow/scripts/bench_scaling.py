"""Scaling study -> CSV (rule bench_scaling): cortex.bench.bench_scaling over config scaling.sizes.

Each size runs in its own spawned process (its peak memory); a spawned child imports this file
as ``__mp_main__``, hence the guard."""
import sys

if __name__ == "__main__":
    sys.stdout = sys.stderr = open(snakemake.log[0], "w", buffering=1)  # noqa: F821 (snakemake object)

    from cortex.bench import bench_scaling

    p = snakemake.params  # noqa: F821
    bench_scaling(sizes=tuple(p.sizes), steps=int(p.steps), repeats=int(p.repeats),
                  csv_path=snakemake.output[0])  # noqa: F821
