"""The picture tool of tools/plot.py: one module per figure, each reading the files the
library and the examples write (CSV metrics, JSON of certify_cartpole and record_auv) and
writing one PNG. docs/pictures.md says which command makes which figure."""
