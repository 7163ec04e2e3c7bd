# The accel component arrives with its own issue; nothing to build yet.
