"""Pure functions on a run's time series and surface profiles (SI units), one module per subject.

* :mod:`~fenics_barring.analysis.spectra` — frequencies: :func:`dominant_frequency`,
  :func:`waterfall` (Fig. 4), :func:`polygon_number` N = f / f_r, :func:`resonance_speeds`
  ω_N = 2π f_n / N;
* :mod:`~fenics_barring.analysis.vibration` — the core's vibration: the settled-load figures of
  a run (:func:`settled_window`, :func:`settled_load_summary`), the amplitude
  (:func:`amplitude_envelope`, :func:`amplitude_at`, Fig. 9), the growth fit :func:`fit_growth`
  (exponential rate 1/s and linear rate m/s, Figs. 3, 6), :func:`fit_free_and_forced`, which
  separates a damped (or growing) free vibration from a steady forced harmonic (a forced
  resonance from a self-excited root, docs/model.md, "Checks" V10), and :func:`free_vibration_fit`, which applies
  it to a run's core displacement after the load ramp or the kick (the explicit stability map's
  dots); :data:`FIT_R2_MIN`, the R² below which a fit is not shown (:func:`fits`);
* :mod:`~fenics_barring.analysis.free_modes` — several damped modes fitted at once
  (:func:`fit_free_modes`: a kicked pair's two coupled vertical modes in the core's record);
* :mod:`~fenics_barring.analysis.surface` — cover surface profiles u_r(s) in the body frame:
  :func:`harmonic_content` (Fig. 8), :func:`nip_position`, :func:`nip_body_coordinate`,
  :func:`front_speed` of the nip waves (Fig. 7), :func:`profile_shift`,
  :func:`core_translation_radial` (the core's rigid translation, to subtract),
  :func:`local_baseline`;
* :mod:`~fenics_barring.analysis.stress` — :func:`von_mises_plane_strain` for renders.

Every public name is importable from here (``analysis.fit_growth``).
"""

from __future__ import annotations

from fenics_barring.analysis.free_modes import FreeMode, FreeModesFit, fit_free_modes
from fenics_barring.analysis.spectra import (dominant_frequency, polygon_number, resonance_speeds, rotation_frequency,
                                             waterfall)
from fenics_barring.analysis.vibration import (FIT_R2_MIN, FreeForcedFit, GrowthFit, amplitude_at, amplitude_envelope,
                                               fit_free_and_forced, fit_growth, fits, free_vibration_fit,
                                               settled_load_summary, settled_window)
from fenics_barring.analysis.surface import (FrontFit, Harmonics, core_translation_radial, fourier_coefficient,
                                             front_distance, front_speed, harmonic_content, local_baseline,
                                             nip_body_coordinate, nip_position, profile_shift)
from fenics_barring.analysis.stress import von_mises_plane_strain

__all__ = ["FIT_R2_MIN", "FreeForcedFit", "FreeMode", "FreeModesFit", "FrontFit", "GrowthFit", "Harmonics",
           "amplitude_at", "amplitude_envelope", "core_translation_radial", "dominant_frequency",
           "fit_free_and_forced", "fit_free_modes", "fit_growth", "fits", "fourier_coefficient",
           "free_vibration_fit", "front_distance", "front_speed", "harmonic_content", "local_baseline",
           "nip_body_coordinate", "nip_position", "polygon_number", "profile_shift", "resonance_speeds",
           "rotation_frequency", "settled_load_summary", "settled_window", "von_mises_plane_strain", "waterfall"]
