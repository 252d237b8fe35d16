"""The monitor's maths: diagnostics, clearance calibration and estimate, the rolling monitor.

``diagnostics`` (spectra, envelope, lines, indicators, fault call), ``calibration`` (curves from
the model), ``store`` (where curves are kept), ``estimator`` (clearance, ISO class, health),
``monitor`` (the rolling core), ``stream_monitor`` (the stream core: sample accounting, window
life cycle, staleness) with ``stream_facts`` (facts, settings, the metadata rule),
``speed_channel``, ``health`` (hysteresis) and ``status`` (updates, events, statuses),
``offline`` (files and logs). May import physics and io; no ROS.
"""
