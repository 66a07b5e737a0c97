import sys, csv
import numpy as np
def front(p):
    t, v = [], []
    for r in csv.DictReader(open(p)):
        if r["quantity"] == "front" and r["probe"] == "bed":
            t.append(float(r["time"])); v.append(float(r["value"]))
    return np.array(t), np.array(v)
runs = [a.split("=", 1) for a in sys.argv[1:]]
ts = [0.6, 0.8, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5]
print("run".ljust(14) + "".join(f"{t:>7.2f}" for t in ts))
for name, p in runs:
    t, v = front(p)
    print(name.ljust(14) + "".join(f"{np.interp(x, t, v) if x <= t[-1] + 1e-9 else float('nan'):7.3f}" for x in ts))
