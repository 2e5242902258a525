"""Accuracy runs + reference -> error against wall time (rule accuracy_table)."""
import sys

sys.stdout = sys.stderr = open(snakemake.log[0], "w", buffering=1)  # noqa: F821 (snakemake object)

from cortex.summary import accuracy_table, write_summary

table = accuracy_table(snakemake.input.runs, snakemake.input.reference, snakemake.params.time)  # noqa: F821
write_summary(table, snakemake.output[0])  # noqa: F821
print(table.to_string())
