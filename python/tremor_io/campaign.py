"""A campaign directory of `tremor sweep` (docs/sweep.md): index.csv and its points."""
import csv
import io
import os

import numpy as np

from ._h5 import TremorFileError
from .run import parse_toml

STATUSES = ("pending", "running", "done", "failed")


class Point:
    """One row of index.csv: ``index``, ``dir`` (absolute), ``status``, ``values`` (the varied
    scene keys, in --set spelling, as Python values) and ``text`` (the same as written)."""

    def __init__(self, index, dir, status, values, text):
        self.index, self.dir, self.status, self.values, self.text = index, dir, status, values, text

    @property
    def name(self):
        return os.path.basename(self.dir)

    @property
    def done(self):
        return self.status == "done"

    def run(self):
        from .run import load_run
        return load_run(self.dir)

    def analysis(self):
        from .analysis import load_analysis
        return load_analysis(self.dir)

    def __repr__(self):
        return f"Point({self.index}, {self.name}, {self.status})"


def read_index(path):
    """Parses an index.csv (RFC 4180, as Tremor's src/files/csv.hpp writes it: quoted fields may
    hold commas, doubled quotes and line breaks; CRLF or LF) into (keys, rows of dicts). Refuses
    a malformed file (an unterminated quote, text after a closing quote, a row that does not fit
    the header), naming the file and the line the record starts on."""
    path = os.fspath(path)
    with open(path, newline="", encoding="utf-8") as f:
        text = f.read()
    reader = csv.reader(io.StringIO(text, newline=""), strict=True)
    start = 1  # the line the next record starts on (reader.line_num is the last line read)

    def malformed(e):
        why = str(e)
        if "unexpected end of data" in why:
            why = "unterminated quoted field (no closing double quote before the end of the file)"
        return TremorFileError(f"{path}: line {start}: {why}")

    try:
        header = next(reader)
    except StopIteration:
        raise TremorFileError(f"{path}: empty file") from None
    except csv.Error as e:
        raise malformed(e) from None
    if header[:3] != ["point", "dir", "status"]:
        raise TremorFileError(f"{path}: line 1: the header must start with point,dir,status (found {header[:3]})")
    rows = []
    try:
        while True:
            start = reader.line_num + 1
            fields = next(reader, None)
            if fields is None:
                break
            if not fields:
                continue  # a blank line
            if len(fields) != len(header):
                raise TremorFileError(f"{path}: line {start}: {len(fields)} fields, the header has {len(header)}")
            rows.append(dict(zip(header, fields)))
    except csv.Error as e:
        raise malformed(e) from None
    return header[3:], rows


class Campaign:
    """A campaign directory: ``keys`` (the varied scene keys), ``points`` (Point, by index),
    the campaign file's text (``campaign_toml``), and helpers that gather the analysed
    numbers of the done points."""

    def __init__(self, path):
        self.dir = os.path.abspath(os.fspath(path))
        index = os.path.join(self.dir, "index.csv")
        if not os.path.isfile(index):
            raise FileNotFoundError(f"{index}: no such file (not a campaign directory, or `tremor sweep --status` "
                                    f"has not merged the shards yet)")
        self.keys, rows = read_index(index)
        self.points = []
        for k, row in enumerate(rows):
            where = f"{index}: point row {k + 1}"
            if row["status"] not in STATUSES:
                raise TremorFileError(f"{where}: status {row['status']!r} is not one of {', '.join(STATUSES)}")
            try:
                number = int(row["point"])
            except ValueError:
                raise TremorFileError(f"{where}: point {row['point']!r} is not a number") from None
            text = {key: row[key] for key in self.keys}
            values = {key: parse_toml(f"v = {cell}", f"{where}, {key}")["v"] for key, cell in text.items()}
            self.points.append(Point(number, os.path.join(self.dir, row["dir"]), row["status"], values, text))
        campaign_file = os.path.join(self.dir, "campaign.toml")
        self.campaign_toml = open(campaign_file, encoding="utf-8").read() if os.path.isfile(campaign_file) else None

    def __len__(self):
        return len(self.points)

    def __iter__(self):
        return iter(self.points)

    def __getitem__(self, k):
        return self.points[k]

    def counts(self):
        """Points per status."""
        return {s: sum(p.status == s for p in self.points) for s in STATUSES}

    @property
    def done(self):
        return [p for p in self.points if p.done]

    def values(self, key, points=None):
        """One varied key's values over `points` (default: the done points), as an array."""
        return np.array([p.values[key] for p in (self.done if points is None else points)])

    def global_values(self, name, points=None):
        """An attribute of /global of each point's analysis.h5 (e.g. "mu_wall", "gap"), over
        `points` (default: the done points), as an array."""
        return np.array([p.analysis().global_[name] for p in (self.done if points is None else points)], dtype=float)

    def collapse(self):
        from .results import load_collapse
        return load_collapse(self.dir)

    def __repr__(self):
        counts = ", ".join(f"{n} {s}" for s, n in self.counts().items() if n)
        return f"Campaign({self.dir}: {len(self.points)} points, {counts})"


def load_campaign(path):
    """Reads a campaign directory (its index.csv; `tremor sweep --status` merges the shards')."""
    return Campaign(path)
