"""The bound on a depth frame's size, stated once for the message (``messages.camera_rgbd.TDepth.validate``) and
the depth codecs (``depthcodec.decode``): a frame's decoded size follows from the width and height it states, so
bounding those bounds what any decoder allocates, before anything is decoded. No imports: both sides read it."""

#: the longest side a depth frame may state, px: its decoded size (width x height x 2 bytes, at most 32 MiB) is
#: bounded by its declared size before anything is decoded
MAX_DEPTH_SIDE = 4096
#: the most pixels a depth frame may state
MAX_DEPTH_PIXELS = MAX_DEPTH_SIDE * MAX_DEPTH_SIDE
