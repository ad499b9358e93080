"""What every robot's link process shares, whatever its protocol (Go1 UDP, Go2 DDS).

The link to a robot runs in its own OS process, served to one controlling service (and any
number of watch-only observers) over a Unix socket:

    service (LinkClient) ──frames──► LinkServer ──RobotEnd──► the robot's protocol

Shared here: the framing of the socket (`frames.py`), the process's start, socket path, lock
file and log (`process.py`, `lock.py`, `starter.py`), the controller's heartbeat and the
stop-on-silence rule (`heartbeat.py`, `server.py`), the session of one service (`session.py`),
the client the service holds (`client.py`) and the settings every link has (`settings.py`).
A robot plugs in its `RobotEnd` (`end.py`): what it streams, how it stops, lowers and stands
up, and what its state and health are (`robot_driver/go1/udp_link.py`,
`robot_driver/go2/dds_link.py`).
"""
