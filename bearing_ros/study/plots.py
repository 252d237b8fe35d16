"""The report figure of ``bearing-ros analyze --plot``: waveform, spectrum, envelope spectrum."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np

from ..analysis.diagnostics import Analysis
from ..analysis.spectra import amplitude_spectrum
from ..analysis.estimator import HealthReport
from ..analysis.offline import Settings
from ..analysis.status import clearance_text
from ..physics.bearing import fault_frequencies

if TYPE_CHECKING:
    from ..bench.rig import Pair


def pyplot() -> Any:
    """matplotlib's pyplot on the Agg backend (files only; imported when a figure is drawn)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig: Any, path: Path, option: str) -> None:
    """Write ``fig`` to ``path`` (PNG, 110 dpi) and close it.

    Raises:
        ValueError: naming ``option`` and the file when it cannot be written.
    """
    try:
        fig.savefig(path, dpi=110)
    except OSError as exc:
        raise ValueError(f"{option} {path}: cannot write ({exc.strerror})") from exc
    finally:
        pyplot().close(fig)


def report_figure(path: Path, x: np.ndarray, settings: Settings, report: HealthReport,
         analysis: Analysis | None) -> None:
    """Waveform, Welch spectrum and envelope spectrum with the fault frequencies marked."""
    plt = pyplot()
    fs = settings.fs_hz
    spectrum = analysis.spectrum if analysis else amplitude_spectrum(x, fs)
    freqs = fault_frequencies(settings.bearing, report.features["shaft_hz_measured"] * 60)
    fig, axes = plt.subplots(3, 1, figsize=(10, 9))
    t = np.arange(x.size) / fs
    axes[0].plot(t, x, lw=0.5)
    unit = "m/s$^2$" if settings.unit == "m/s^2" else settings.unit
    axes[0].set(xlabel="time (s)", ylabel=f"acceleration ({unit})",
                title=f"{settings.bearing.name}: fault {report.fault} "
                      f"({report.fault_confidence:.2f}), {clearance_text(report)}, "
                      f"{report.health}")
    axes[1].semilogy(spectrum.freqs_hz, spectrum.amplitude, lw=0.6)
    axes[1].axvspan(report.features["band_low_hz"], report.features["band_high_hz"], alpha=0.15,
                    color="tab:orange", label="envelope band")
    axes[1].set(xlabel="frequency (Hz)", ylabel=f"amplitude ({unit})")
    axes[1].legend(loc="upper right")
    env_f, env_a = report.envelope_freqs_hz, report.envelope_amplitude
    top = 3.5 * max(freqs.bpfi_hz, freqs.bpfo_hz)
    keep = env_f <= top
    axes[2].plot(env_f[keep], env_a[keep], lw=0.7, color="k")
    for (name, f0), color in zip((("fr", freqs.fr_hz), ("FTF", freqs.ftf_hz),
                                  ("BPFO", freqs.bpfo_hz), ("BPFI", freqs.bpfi_hz),
                                  ("2 BSF", 2 * freqs.bsf_hz)),
                                 ("tab:gray", "tab:olive", "tab:blue", "tab:red", "tab:green")):
        for h in (1, 2, 3):
            if h * f0 <= top:
                axes[2].axvline(h * f0, color=color, lw=0.8, ls="--",
                                label=name if h == 1 else None)
    axes[2].set(xlabel="frequency (Hz)", ylabel=f"squared envelope ({unit})$^2$",
                title="squared envelope spectrum (fault frequencies at the speed the lines give)")
    axes[2].legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    save_figure(fig, path, "--plot")


def rig_overlay_figure(path: Path, pairs: Sequence["Pair"]) -> None:
    """``bearing-ros bench-rig --figure``: per pair (:class:`~bearing_ros.bench.rig.Pair`, one
    row each) the real and simulated Welch PSD (dB of the record's units^2/Hz) and squared
    envelope spectra (log scale, in the real record's analysis band, up to 4 BPFI)."""
    plt = pyplot()
    fig, axes = plt.subplots(len(pairs), 2, figsize=(10, 2.2 * len(pairs)), squeeze=False)
    for (ax_p, ax_e), p in zip(axes, pairs):
        r = p.case.record
        what = f"{p.case.bench} {r.record} ({r.condition}, {r.rpm:g} rpm)"
        for m, label, style in ((p.real, "real", dict(lw=0.7, color="k")),
                                (p.sim, "simulated", dict(lw=0.7, color="tab:red", alpha=0.8))):
            ax_p.plot(p.freqs_hz, 10 * np.log10(np.maximum(m.psd, 1e-300)), label=label, **style)
            env = m.envelope
            top = 4 * fault_frequencies(r.bearing, r.rpm).bpfi_hz
            keep = (env.freqs_hz > 0) & (env.freqs_hz <= top)
            ax_e.semilogy(env.freqs_hz[keep], env.amplitude[keep], label=label, **style)
        unit = r.units if r.units in ("g", "m/s^2") else "unit"
        ax_p.set(xlim=(0, 0.5 * p.fs_hz), ylabel=f"PSD (dB {unit}$^2$/Hz)", title=what)
        lo, hi = p.real.band_hz
        ax_e.set(ylabel=f"envelope ({unit}$^2$)", title=f"envelope of {lo:.0f}-{hi:.0f} Hz")
        ax_p.legend(loc="upper right", fontsize=7)
    axes[-1][0].set_xlabel("frequency (Hz)")
    axes[-1][1].set_xlabel("envelope frequency (Hz)")
    fig.tight_layout()
    save_figure(fig, path, "--figure")
