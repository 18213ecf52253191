#!/usr/bin/env python3
"""Reference for the Extra-Trees test (controller/tests/rl_extra_trees.rs): Friedman #1 data and
scikit-learn's ExtraTreesRegressor test error with the same M, K and n_min. Run outside CI; the
output is committed.

  pip install scikit-learn
  python3 scripts/rl/friedman_reference.py > controller/tests/data/friedman1.json
"""
import json
import sys

import numpy as np
import sklearn
from sklearn.datasets import make_friedman1
from sklearn.ensemble import ExtraTreesRegressor

X_train, y_train = make_friedman1(n_samples=2000, n_features=10, noise=1.0, random_state=0)
X_test, y_test = make_friedman1(n_samples=1000, n_features=10, noise=1.0, random_state=1)
M, K, N_MIN = 50, 10, 2
mses = []
for rs in range(5):
    et = ExtraTreesRegressor(n_estimators=M, max_features=K, min_samples_split=N_MIN, bootstrap=False, random_state=rs)
    et.fit(X_train, y_train)
    mses.append(float(np.mean((et.predict(X_test) - y_test) ** 2)))
json.dump({
    "sklearn": sklearn.__version__, "trees": M, "k": K, "n_min": N_MIN,
    "sklearn_test_mse": float(np.mean(mses)), "sklearn_test_mse_runs": mses,
    "x_train": X_train.round(12).tolist(), "y_train": y_train.round(12).tolist(),
    "x_test": X_test.round(12).tolist(), "y_test": y_test.round(12).tolist(),
}, sys.stdout)
print()
