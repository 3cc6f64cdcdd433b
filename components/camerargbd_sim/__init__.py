"""camerargbd_sim."""
