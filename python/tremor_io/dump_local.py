"""LAMMPS `dump local` text files, as `tremor export --contacts` writes them (docs/export.md).

Each frame is

    ITEM: TIME
    <time>
    ITEM: TIMESTEP
    <step>
    ITEM: NUMBER OF ENTRIES
    <n>
    ITEM: BOX BOUNDS pp pp ff
    <xlo> <xhi>
    <ylo> <yhi>
    <zlo> <zhi>
    ITEM: ENTRIES <column> <column> ...
    <n lines of numbers>

(``ITEM: TIME`` is optional, as in LAMMPS). ``read_dump_local(path)`` returns the frames as a
list of ``LocalFrame``: ``step``, ``time`` (None without ``ITEM: TIME``), ``bounds`` (3 x 2),
``boundary`` (the three flags) and ``columns``, a dict of numpy arrays by column name, in the
file's order.
"""
import os

import numpy as np

from ._h5 import TremorFileError


class LocalFrame:
    def __init__(self, step, time, bounds, boundary, columns):
        self.step = step
        self.time = time
        self.bounds = bounds
        self.boundary = boundary
        self.columns = columns

    def __len__(self):
        first = next(iter(self.columns.values()), None)
        return 0 if first is None else len(first)

    def __getitem__(self, name):
        return self.columns[name]

    def __repr__(self):
        return f"LocalFrame(step {self.step}: {len(self)} entries of {', '.join(self.columns)})"


def read_dump_local(path):
    """Every frame of a LAMMPS dump local file; a malformed file raises TremorFileError
    naming the line."""
    path = os.fspath(path)
    with open(path) as f:
        lines = f.read().split("\n")
    frames = []
    k = 0

    def fail(message):
        raise TremorFileError(f"{path}: line {k + 1}: {message}")

    def expect(prefix):
        nonlocal k
        if k >= len(lines) or not lines[k].startswith(prefix):
            fail(f"expected {prefix!r}, found {lines[k] if k < len(lines) else 'the end of the file'!r}")
        header = lines[k][len(prefix):].split()
        k += 1
        return header

    def number(kind):
        nonlocal k
        if k >= len(lines):
            fail("the file ends inside a frame")
        try:
            value = kind(lines[k].strip())
        except ValueError:
            fail(f"not a number: {lines[k]!r}")
        k += 1
        return value

    while k < len(lines) and lines[k].strip():
        time = None
        if lines[k].startswith("ITEM: TIME"):
            expect("ITEM: TIME")
            time = number(float)
        expect("ITEM: TIMESTEP")
        step = number(int)
        expect("ITEM: NUMBER OF ENTRIES")
        n = number(int)
        boundary = expect("ITEM: BOX BOUNDS")
        bounds = []
        for _ in range(3):
            if k >= len(lines):
                fail("the file ends inside the box bounds")
            try:
                bounds.append([float(v) for v in lines[k].split()[:2]])
            except ValueError:
                fail(f"not a box bound: {lines[k]!r}")
            k += 1
        names = expect("ITEM: ENTRIES")
        if not names:
            fail("ITEM: ENTRIES names no columns")
        rows = []
        for _ in range(n):
            if k >= len(lines):
                fail(f"the file ends after {len(rows)} of {n} entries")
            fields = lines[k].split()
            if len(fields) != len(names):
                fail(f"{len(fields)} fields, ITEM: ENTRIES names {len(names)}")
            try:
                rows.append([float(v) for v in fields])
            except ValueError:
                fail(f"not a number in {lines[k]!r}")
            k += 1
        table = np.array(rows, dtype=float).reshape(n, len(names))
        columns = {name: table[:, c] for c, name in enumerate(names)}
        frames.append(LocalFrame(step, time, np.array(bounds), boundary, columns))
    return frames
