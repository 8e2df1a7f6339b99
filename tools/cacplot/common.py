"""What every figure shares: the input errors, the readers of CSV and JSON with the checks
that turn a bad file into a message naming the file and the field, and the PNG writer."""

import csv
import json
import math
import os

#: Pixels per inch of every PNG: the figure sizes below are in inches, so a picture is
#: size * DPI pixels, whatever the machine's matplotlib defaults.
DPI = 100

#: One colour map for every certificate in every figure, so that a colour means the same
#: value everywhere (0 = certainly unsafe, 1 = certainly safe).
CERTIFICATE_CMAP = "viridis"


class InputError(Exception):
    """A file the tool cannot draw: missing, empty, malformed or lacking a field."""


def matplotlib_pyplot():
    """pyplot on the Agg backend (files only, no display), or an InputError saying how to
    get matplotlib."""
    try:
        import matplotlib
    except ImportError:
        raise InputError("this needs matplotlib (Debian: apt-get install python3-matplotlib, "
                         "then run Debian's /usr/bin/python3)") from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _open_text(path):
    if not os.path.exists(path):
        raise InputError("%s: no such file" % path)
    if os.path.isdir(path):
        raise InputError("%s: is a directory" % path)
    if os.path.getsize(path) == 0:
        raise InputError("%s: empty file" % path)
    try:
        return open(path, encoding="utf-8", newline="")
    except OSError as e:
        raise InputError("%s: %s" % (path, e.strerror)) from None


def read_csv(path, required):
    """The rows of a CSV with a header, as dicts of floats. Every column in `required` must
    be in the header and hold a number in every row; other columns are kept as text."""
    with _open_text(path) as f:
        reader = csv.reader(f)
        try:
            header = next(reader)
        except StopIteration:
            raise InputError("%s: empty file" % path) from None
        except csv.Error as e:
            raise InputError("%s: not CSV (%s)" % (path, e)) from None
        header = [h.strip() for h in header]
        missing = [c for c in required if c not in header]
        if missing:
            raise InputError("%s: missing column%s %s (the header has: %s)"
                             % (path, "s" if len(missing) > 1 else "", ", ".join(missing),
                                ", ".join(header) or "nothing"))
        rows = []
        try:
            for line_no, values in enumerate(reader, start=2):
                if not values or all(not v.strip() for v in values):
                    continue
                if len(values) != len(header):
                    raise InputError("%s:%d: %d fields, the header has %d"
                                     % (path, line_no, len(values), len(header)))
                row = dict(zip(header, (v.strip() for v in values)))
                for c in required:
                    row[c] = number(row[c], "%s:%d: column %s" % (path, line_no, c))
                rows.append(row)
        except csv.Error as e:
            raise InputError("%s: not CSV (%s)" % (path, e)) from None
    if not rows:
        raise InputError("%s: a header but no rows" % path)
    return rows


def number(text, where):
    """float(text), finite, or an InputError naming `where`."""
    try:
        v = float(text)
    except (TypeError, ValueError):
        raise InputError("%s: '%s' is not a number" % (where, text)) from None
    if not math.isfinite(v):
        raise InputError("%s: '%s' is not finite" % (where, text))
    return v


def read_json(path):
    with _open_text(path) as f:
        try:
            return json.load(f)
        except json.JSONDecodeError as e:
            raise InputError("%s: invalid JSON (%s)" % (path, e)) from None
        except UnicodeDecodeError:
            raise InputError("%s: invalid JSON (not UTF-8 text)" % path) from None


class Fields:
    """Checked access to a JSON object: get("layout.goal.radius") names the file and the
    field when it is missing or of the wrong type."""

    def __init__(self, path, data):
        self.path, self.data = path, data

    def get(self, dotted, kind=None, default=KeyError):
        v = self.data
        walked = []
        for key in dotted.split("."):
            if not isinstance(v, dict):
                raise InputError("%s: field '%s' is not an object"
                                 % (self.path, ".".join(walked) or "<root>"))
            walked.append(key)
            if key not in v:
                if default is not KeyError:
                    return default
                raise InputError("%s: missing field '%s'" % (self.path, ".".join(walked)))
            v = v[key]
        if kind == "number":
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise InputError("%s: field '%s' is not a finite number" % (self.path, dotted))
        elif kind == "list" and not isinstance(v, list):
            raise InputError("%s: field '%s' is not an array" % (self.path, dotted))
        elif kind == "object" and not isinstance(v, dict):
            raise InputError("%s: field '%s' is not an object" % (self.path, dotted))
        return v

    def numbers(self, dotted, shape=None):
        """A field holding an array (or array of arrays) of finite numbers, as nested lists
        of floats, checked against `shape` (a tuple; None entries are free)."""
        v = self.get(dotted, "list")
        return _numbers(v, "%s: field '%s'" % (self.path, dotted), shape or ())


def _numbers(v, where, shape):
    if shape and shape[0] is not None and (not isinstance(v, list) or len(v) != shape[0]):
        n = len(v) if isinstance(v, list) else "not an array"
        raise InputError("%s: expected %d entries, got %s" % (where, shape[0], n))
    if len(shape) > 1:
        if not isinstance(v, list):
            raise InputError("%s is not an array" % where)
        return [_numbers(row, "%s[%d]" % (where, i), shape[1:]) for i, row in enumerate(v)]
    if not isinstance(v, list):
        raise InputError("%s is not an array" % where)
    out = []
    for i, x in enumerate(v):
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
            raise InputError("%s[%d]: %r is not a finite number" % (where, i, x))
        out.append(float(x))
    return out


def save(fig, out):
    """Writes the figure as PNG at DPI, the size set when it was made (no tight cropping,
    so a figure's pixel size is known in advance)."""
    plt = matplotlib_pyplot()
    directory = os.path.dirname(os.path.abspath(out))
    if not os.path.isdir(directory):
        plt.close(fig)
        raise InputError("%s: no such directory" % directory)
    try:
        fig.savefig(out, dpi=DPI, format="png")
    except OSError as e:
        raise InputError("%s: %s" % (out, e.strerror or e)) from None
    finally:
        plt.close(fig)
    w, h = fig.get_size_inches()
    print("wrote %s (%d x %d px)" % (out, round(w * DPI), round(h * DPI)))
