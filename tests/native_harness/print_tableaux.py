"""Print the Runge-Kutta tableaux the native runtime uses as C data (17 significant digits,
which round-trips every double): Kutta-Merson from cvfmu.engine.integrators, RK45 and DOP853 from
scipy's own classes. Run: python tests/native_harness/print_tableaux.py > .../cvfmu_tableaux.h
"""
import numpy as np
import scipy
from scipy.integrate import DOP853, RK45

from cvfmu.engine.integrators import KuttaMerson


def arr(name, values):
    values = np.asarray(values, dtype=float)
    width = values.shape[1] if values.ndim == 2 else 3  # a matrix prints one row a line
    values = values.ravel()
    body = ",\n    ".join(", ".join(f"{v:.17g}" for v in values[i:i + width])
                          for i in range(0, values.size, width))
    return f"static const double {name}[{values.size}] = {{\n    {body}\n}};\n"


def main():
    print("/* Runge-Kutta tableaux as data, printed by tests/native_harness/print_tableaux.py")
    print(f" * from cvfmu.engine.integrators.KuttaMerson and scipy {scipy.__version__}'s RK45 and DOP853")
    print(" * (17 significant digits: every coefficient is the same double as in Python).")
    print(" * A is row-major n_stages x n_stages; E has n_stages + 1 entries (the last weighs")
    print(" * f(t + h, y_new)). Included by cvfmu_sim.c only. */")
    print("#ifndef CVFMU_TABLEAUX_H\n#define CVFMU_TABLEAUX_H\n")
    for tag, cls in (("KM", KuttaMerson), ("RK45", RK45)):
        s = cls.n_stages
        print(f"#define CVFMU_{tag}_STAGES {s}")
        print(f"#define CVFMU_{tag}_ERROR_ORDER {cls.error_estimator_order}")
        A = np.zeros((s, s))  # scipy's RK45.A is 6 x 5: pad to n_stages x n_stages
        A[:, :np.asarray(cls.A).shape[1]] = np.asarray(cls.A)[:s]
        print(arr(f"cvfmu_{tag.lower()}_A", A))
        print(arr(f"cvfmu_{tag.lower()}_B", cls.B))
        print(arr(f"cvfmu_{tag.lower()}_C", cls.C))
        print(arr(f"cvfmu_{tag.lower()}_E", cls.E))
    s = DOP853.n_stages
    print(f"#define CVFMU_DOP853_STAGES {s}")
    print(f"#define CVFMU_DOP853_ERROR_ORDER {DOP853.error_estimator_order}")
    assert DOP853.A.shape == (s, s)
    print(arr("cvfmu_dop853_A", DOP853.A))
    print(arr("cvfmu_dop853_B", DOP853.B))
    print(arr("cvfmu_dop853_C", DOP853.C))
    print(arr("cvfmu_dop853_E3", DOP853.E3))
    print(arr("cvfmu_dop853_E5", DOP853.E5))
    print("#endif")


if __name__ == "__main__":
    main()
