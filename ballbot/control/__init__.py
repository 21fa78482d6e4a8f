"""Path tracking (paper §V-B): reference paths, Stanley steering, speed profiles, the follower."""
