"""Two runs of one lock-stepped scenario compared bit for bit (experiments/repeatability.py)."""
import json

import numpy as np


def load_log(path):
    """{array name: array} of a recorder log, with 'meta' parsed."""
    with np.load(path) as data:
        out = {k: data[k] for k in data.files}
    out['meta'] = json.loads(str(out['meta']))
    return out


def compare_logs(a, b):
    """Differences between two recorder logs (list of str, empty when bit-for-bit equal).
    The meta data is compared too, except the diagnostics snapshot."""
    diffs = []
    for key in sorted(set(a) | set(b)):
        if key == 'meta':
            continue
        if key not in a or key not in b:
            diffs.append(f'{key}: only in run {"1" if key in a else "2"}')
            continue
        x, y = a[key], b[key]
        if x.shape != y.shape:
            diffs.append(f'{key}: shape {x.shape} != {y.shape}')
            continue
        differ = np.nonzero(np.any((x != y) & ~(np.isnan(x) & np.isnan(y)),
                                   axis=tuple(range(1, x.ndim))))[0] if x.size else []
        if len(differ):
            row = int(differ[0])
            diffs.append(f'{key}: {len(differ)} of {len(x)} rows differ, the first at row {row} '
                         f'(t {x[row, 0]:.3f} s): {x[row].tolist()} != {y[row].tolist()}')
    ma = {k: v for k, v in a.get('meta', {}).items() if k != 'diagnostics'}
    mb = {k: v for k, v in b.get('meta', {}).items() if k != 'diagnostics'}
    if ma != mb:
        keys = sorted(k for k in set(ma) | set(mb) if ma.get(k) != mb.get(k))
        diffs.append(f'meta differs in {keys}')
    return diffs


def compare_metrics(a, b):
    """Names of the metrics whose values differ (exact; NaN equals NaN)."""
    out = []
    for key in sorted(set(a) | set(b)):
        x, y = a.get(key), b.get(key)
        if x != y and not (isinstance(x, float) and isinstance(y, float) and x != x and y != y):
            out.append(key)
    return out


def lockstep_misses(log):
    """(line_sim's missed lockstep commands, the controller's lock-stepped input misses)."""
    diag = log['meta'].get('diagnostics', {})
    sim = diag.get('line_sim: simulation', {}).get('missed lockstep commands')
    ctrl = diag.get('base: undercarriage controller', {}).get('lock-stepped input misses')
    return (int(sim) if sim is not None else None, int(ctrl) if ctrl is not None else None)
