#!/usr/bin/env python3
"""Pictures of cac runs as PNG, on matplotlib (Debian: python3-matplotlib, for Debian's
/usr/bin/python3):

    plot.py curves METRICS.csv [MORE.csv ...] [--label L ...] -o curves.png    # Fig. 5 shape
    plot.py grid GRID.json -o grid.png              # Fig. 4, certify_cartpole --grid-json
    plot.py auv EPISODE.json [...] -o auv.png       # Fig. 6-7, tools/record_auv
    plot.py q1 models/auv_pool.cac -o q1.png        # Fig. 8, through the cac package

docs/pictures.md has each figure's whole recipe. The figures live in tools/cacplot/."""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from cacplot.cli import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())
