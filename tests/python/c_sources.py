"""What the Python tests read from the C sources, so that each fact stays in one place."""

import os
import re

REPO = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))


def metrics_header():
    """kMetricsHeader of examples/example_util.h: the columns every metrics CSV has
    (train_cartpole --metrics, table2, the package's train(metrics=...))."""
    with open(os.path.join(REPO, "examples", "example_util.h")) as f:
        body = re.search(r"kMetricsHeader\[\] =(.*?);", f.read(), re.S).group(1)
    return "".join(re.findall(r'"([^"]*)"', body)).replace("\\n", "")
