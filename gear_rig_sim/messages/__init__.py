"""The rig's messages, knowing no middleware: the ROS 2 message types and topics (``interface``),
their CDR bytes from templates (``cdr``) and the schedule that turns a sample block into the
messages of one tick (``schedule``). The live node (``ros``) and the recorder (``recording``)
both stand on it."""
