"""The MAVLink a ground station speaks with ArduSub, in the pieces a Vehicle composes.

connection (the link: its receive and heartbeat threads, the waits), over it commands, missions and params
(one protocol each, functions of a Connection); beside them what the messages mean (ardusub, statustext),
the vehicle clock's rate (clock) and the errors they raise (errors). Imports run downward in that order.
"""
