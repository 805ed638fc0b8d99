#!/usr/bin/env python3
"""Average the vertex positions of OBJ files that differ only in their coordinates (copies of one
marked asset for different recipients): `average_obj.py OUT IN1 IN2 ...`. Every other line is
taken from the first input. Weights: equal."""
import sys


def vertices(path):
    out = []
    with open(path) as f:
        for line in f:
            if line.startswith("v "):
                out.append([float(x) for x in line.split()[1:4]])
    return out


def main():
    out, ins = sys.argv[1], sys.argv[2:]
    vs = [vertices(p) for p in ins]
    n = len(vs[0])
    if any(len(v) != n for v in vs):
        sys.exit("inputs have different vertex counts")
    k = 0
    with open(ins[0]) as f, open(out, "w") as o:
        for line in f:
            if line.startswith("v "):
                avg = [sum(v[k][c] for v in vs) / len(vs) for c in range(3)]
                o.write("v %.9f %.9f %.9f\n" % tuple(avg))
                k += 1
            else:
                o.write(line)


if __name__ == "__main__":
    main()
