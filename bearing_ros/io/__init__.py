"""Data in and out: signal records (npy, npz, csv, wav), the stream wire format, MCAP logs.

``records`` (read and write signal files), ``stream`` (chunk layout and stream metadata),
``mcap`` (rosbag2-layout logs: QoS, message definitions, CDR, writer, reader, the stream in a log),
``files`` (files written whole and only where they are named: no write through a link).
May import :mod:`bearing_ros.physics` (bearing geometry in metadata); no analysis, no ROS.
"""
