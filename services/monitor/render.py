"""The monitor's screen: a snapshot as lines of text that fit a terminal."""

from __future__ import annotations

from schemas.monitor import MonitorSnapshot


def _f(v: float | None, fmt: str = ".1f", unit: str = "") -> str:
    return "-" if v is None else f"{v:{fmt}}{unit}"


def render(s: MonitorSnapshot, width: int = 120) -> str:
    out = [f"auv monitor  vehicle {s.vehicle}  via {s.endpoint}  {s.wall}", ""]
    since = f" since {_f(s.mode_since_s, '.0f', ' s')}" if s.mode_since_s is not None else ""
    out.append(f"mode {s.mode.value if s.mode else '-':9s}{since}    mission time "
               f"{_f(s.t_s, '.1f', ' s')}")
    if s.real_time_factor is not None:
        out.append(f"clock     x{s.real_time_factor:g} of real time   lockstep "
                   f"{s.lockstep_waits} waits, {s.lockstep_wait_s:.1f} s wall, "
                   f"{s.lockstep_lapses} lapses{'   computing: real time' if s.computing else ''}")
    n = s.nav
    if n:
        out.append(f"position  N {n.north_m:7.1f} m  E {n.east_m:7.1f} m  depth {n.depth_m:5.1f} m"
                   f"  altitude {_f(n.altitude_m, '5.1f', ' m')}  heading {n.heading_deg:5.1f}"
                   f" deg  {n.surge_mps:.2f} m/s")
    else:
        out.append("position  (no navigation yet)")
    m = s.mission
    if m:
        skipped = f", {m.subareas_skipped} skipped" if m.subareas_skipped else ""
        out.append(f"mission   {m.phase.value:10s} subareas {m.subareas_done}/{m.subareas_total}"
                   f"{skipped}   flying {m.current or '-'}   planning {m.planning or '-'}")
    else:
        out.append("mission   (no mission status yet)")
    out.append("")
    out.append(f"targets found: {len(s.targets)}    gaps found: {len(s.gaps)}")
    for t in s.targets[:6]:
        out.append(f"  T{t.id}  [{t.center_m[0]:7.1f}, {t.center_m[1]:7.1f}]  "
                   f"{t.size_m[0]:.1f} x {t.size_m[1]:.1f} x {t.size_m[2]:.1f} m  "
                   f"yaw {t.yaw_deg:5.1f}  top {t.top_depth_m:5.1f} m")
    for g in s.gaps[:6]:
        out.append(f"  G{g.id}  {g.area_m2:8.0f} m2 in {g.cells} cells")
    out.append("")
    out.append(f"{'service':12s} {'live':5s} {'state':9s} {'pid':>7s} {'up s':>7s} "
               f"{'msg/s in':>9s} {'out':>7s} {'rejected':>9s}  detail")
    for sv in s.services:
        rin = sum(v for k, v in sv.rates_hz.items() if k.startswith("in "))
        rout = sum(v for k, v in sv.rates_hz.items() if k.startswith("out "))
        out.append(f"{sv.name:12s} {'yes' if sv.alive else 'NO':5s} {sv.state or '-':9s} "
                   f"{sv.pid or '-':>7} {_f(sv.uptime_s, '.0f'):>7s} {rin:9.1f} {rout:7.1f} "
                   f"{sum(sv.rejected.values()):9d}  {sv.detail}")
    out.append("")
    out.append("frontseat events")
    for e in s.events:
        out.append(f"  {e.t_s:8.1f} {e.kind:18s} -> {e.mode.value:9s} {e.reason}")
    out.append("")
    out.append("latest log records")
    for r in s.logs:
        fields = " ".join(f"{k}={v}" for k, v in list(r.fields.items())[:4])
        out.append(f"  {_f(r.t_s, '8.1f')} {r.service:10s} {r.level:7s} {r.event} {fields}")
    return "\n".join(line[:width] for line in out)
