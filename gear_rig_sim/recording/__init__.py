"""Files: the MCAP recorder (rosbag2 layout, ``recorder`` over the chunk writer ``mcapfile``),
its reader (``dataset``) and CSV/NPZ export (``export``)."""
