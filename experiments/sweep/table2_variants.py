"""table2.c's variants as the sweep schedules them and the report orders them: one list for
both scripts. tests/experiments/test_table2_sweep.py checks it against `table2 --help`."""

# The paper's five in its Table II's order, then ours.
NAMES = ("to0.5", "to0.25", "stage1", "unrestricted", "cac", "cac_anchor", "cac_gate",
         "cac_floor", "cac_halve")
PAPER = ("to0.5", "to0.25", "stage1", "unrestricted", "cac")  # the sweep's default
# Continue their seed's stage 1 (DIR/seed-S/stage1.final.cac).
STAGE2 = ("unrestricted", "cac", "cac_anchor", "cac_gate", "cac_floor", "cac_halve")
