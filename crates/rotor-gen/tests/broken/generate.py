#!/usr/bin/env python3
"""Regenerate the broken models that are awkward to write by hand: binary
garbage, a 100k-character line and 200 nested parentheses. Deterministic
(fixed seed); run from this folder: `python3 generate.py`."""
import random

base = open("base.rotor.txt").read().split("\n", 3)[3]

def write(name, what, codes, text, mode="w"):
    head = "".join(f"# {l}\n" for l in what.split("\n")) + f"# expect: {codes}\n"
    if mode == "wb":
        open(f"{name}.rotor", "wb").write(head.encode() + text)
    else:
        open(f"{name}.rotor", "w").write(head + text)

rng = random.Random(7)
garbage = bytes([0, 0xff, 0xfe, 0x80, 0xc3, 0x28, 0x0a]) + bytes(rng.randrange(256) for _ in range(400))
write("binary_garbage", "Binary garbage: random bytes with NUL and invalid UTF-8 after this header.",
      "E0007", garbage, mode="wb")

# Text, but not UTF-8: Latin-1 letters in a name and stray high bytes.
latin1 = base.replace("Lhat", "Lh\u00e4t").replace("let R = L*Lh\u00e4t", "let R = L*Lh\u00e4t \u00b0\u00b1")
write("invalid_utf8", "A Latin-1 file, not UTF-8: the bytes of `\u00e4`, `\u00b0` and `\u00b1` are not valid UTF-8.",
      "E0001", latin1.encode("latin-1"), mode="wb")

# Terminal escape sequences and a bidirectional override: shown escaped.
ctrl = base.replace("let R = L*Lhat", "let R = L*Lhat \x1b[31m\x1b[0m").replace(
    "potential U_g = m*g*dot(R, Z)", "potential U_g = m*g*dot(R, Z) \u202e")
write("control_characters", "Control characters: an ANSI colour escape and a right-to-left override, which\nmust never reach the terminal raw.",
      "E0001", ctrl)

# 100k characters in one expression with one misspelt name near its end.
terms = " + ".join(["0.001*cos(theta)^2"] * 5200) + " + 0.001*cos(thetta)^2"
assert len(terms) > 100_000
write("very_long_line", "A 100k-character expression on one line with a misspelt name near its end.",
      "E0101", base.replace("let V = dt(R)", f"let V = dt(R)\nlet c2 = {terms}"))

nested = "(" * 200 + "theta" + ")" * 200
write("deep_nesting", "200 nested parentheses (the limit is 64).", "E0005",
      base.replace("let V = dt(R)", f"let V = dt(R)\nlet deep = {nested}"))
