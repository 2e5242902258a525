"""A 3D furrow trajectory -> shapes at key times coloured by zeta and v^n (rule render_shapes)."""
import sys

sys.stdout = sys.stderr = open(snakemake.log[0], "w", buffering=1)  # noqa: F821 (snakemake object)

from cortex.io import load_dataset
from cortex.render import render_shapes

render_shapes(load_dataset(snakemake.input[0]), snakemake.params.times, snakemake.output[0])  # noqa: F821
