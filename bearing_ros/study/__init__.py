"""The paper's parameter study and the figures: sweep over clearance, load, speed and condition.

``grid`` (the study's axes, their defaults and cases), ``sweep`` (the cases simulated and
analysed, the rank correlations), ``figures`` (the paper's figures),
``plots`` (the report figure of ``bearing-ros analyze --plot``).
May import physics, io and analysis; no ROS. Matplotlib is imported only when drawing.
"""
