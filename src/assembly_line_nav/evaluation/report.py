"""A scenario's metrics against its targets, and the table `make experiment` prints."""
import math

CONTROLLERS = ('compensated', 'nominal')


def check_targets(metrics, targets):
    """{name: {target, value, met}} for the target controller's bounded metrics."""
    out = {}
    for key, bound in (targets or {}).items():
        value = metrics.get(key)
        met = isinstance(value, (int, float)) and math.isfinite(value) and value <= float(bound)
        out[key] = {'target': float(bound), 'value': value, 'met': bool(met)}
    return out


DEFAULT_SUMMARY_KEYS = ('max_deviation_m', 'rms_deviation_m', 'max_drift_m',
                        'max_heading_drift_deg', 'final_error_m', 'peak_wheel_torque_nm',
                        'peak_steer_torque_nm', 'peak_drive_torque_nm')


def summary_table(name, result, summary_keys=DEFAULT_SUMMARY_KEYS):
    keys = [k for k in summary_keys if any(k in result.get(c, {}) for c in CONTROLLERS)]
    lines = [f'scenario {name}: {result.get("description", "")}',
             f'{"metric":<26}{"compensated":>14}{"nominal":>14}{"target":>12}']
    targets = result.get('targets', {})
    for k in keys:
        row = f'{k:<26}'
        for c in CONTROLLERS:
            v = result.get(c, {}).get(k)
            row += f'{v:>14.4f}' if isinstance(v, (int, float)) else f'{"-":>14}'
        t = targets.get(k, {}).get('target')
        mark = '' if t is None else (' ok' if targets[k]['met'] else ' MISSED')
        row += f'{t:>12.4f}{mark}' if t is not None else f'{"":>12}'
        lines.append(row)
    lines.append('plots:')
    lines += [f'  {p}' for p in result.get('plots', [])]
    lines.append(f'metrics: {result.get("metrics_file", "")}')
    return '\n'.join(lines)
