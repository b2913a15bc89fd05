"""Files: the MCAP recording (``sink`` the rig's topics, ``recorder`` the rosbag2 layout over the
chunk writer ``mcapfile``, ``rosbag2`` its metadata, ``batch`` the batch loop), its reader
(``dataset``, over the checked MCAP pass of ``mcapread``) and CSV/NPZ export (``export``)."""
