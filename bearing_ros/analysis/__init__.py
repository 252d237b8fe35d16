"""The monitor's maths: diagnostics, clearance calibration and estimate, the rolling monitor.

The one-window analysis, ``diagnostics`` (``analyze``: the pieces in order, ``Analysis``), joins
``diagnostics_config`` (its settings), ``spectra`` (Welch and envelope spectra), ``order`` (shaft
angle, angular resampling), ``kurtogram`` (the demodulation band), ``lines`` (the envelope lines
and their search), ``speed`` (the speed refined from the lines), ``decision`` (each family's
evidence, the fault call) and ``indicators`` (RMS, kurtosis, ..., centroid); ``rolling`` runs it on
a stream. Then ``calibration`` (curves from the model, where they are kept),
``estimator`` (clearance, ISO class, health), ``monitor`` (the rolling core), ``stream_monitor``
(the stream core: sample accounting, window life cycle, staleness) with ``stream_facts`` (facts,
settings, the metadata rule), ``speed_channel``, ``health`` (hysteresis) and ``status`` (updates,
events, statuses), ``offline`` (files and logs). May import physics and io; no ROS.
"""
