"""A 3D furrow trajectory -> GIF animation coloured by zeta (rule animate)."""
import sys

sys.stdout = sys.stderr = open(snakemake.log[0], "w", buffering=1)  # noqa: F821 (snakemake object)

from cortex.io import load_dataset
from cortex.render import animate

animate(load_dataset(snakemake.input[0]), snakemake.output[0], fps=snakemake.params.fps)  # noqa: F821
