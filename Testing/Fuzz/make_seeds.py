#!/usr/bin/env python3
"""Writes the seed corpus of cqFuzzKernel (Testing/Fuzz/corpus): for each of
the five modes, inputs of all-zero parameters (the exact features: corners,
reference tet, unperturbed patch), all-0x80 (Unit() = 0: mid values) and
seeded random bytes; mode 4 reads its transfer functions and settings after
the mesh, so its inputs are longer. Deterministic: rerunning rewrites the
same files (modes are drawn in order: one added last leaves the others' seeds
as they were).
The regress-* files beside them are inputs the fuzzer once failed on, kept
so that ctest (FuzzCorpusReplay) replays them on every run."""
import os
import random

here = os.path.dirname(os.path.abspath(__file__))
out = os.path.join(here, "corpus")
os.makedirs(out, exist_ok=True)
rng = random.Random(20261213)
for mode in range(5):
    length = 96 if mode < 4 else 320
    lengths = [24, 64, 160] if mode < 4 else [96, 192, 320]
    seeds = [bytes([mode]) + bytes(length), bytes([mode]) + bytes([0x80] * length)]
    for _ in range(14):
        seeds.append(bytes([mode]) + bytes(rng.randrange(256) for _ in range(rng.choice(lengths))))
    for k, s in enumerate(seeds):
        with open(os.path.join(out, "mode%d-%02d" % (mode, k)), "wb") as f:
            f.write(s)
