"""Mission recordings: rosbag2-compatible MCAP bags, written crash-safe and read back offline."""
