"""ROS 2 helpers shared by every HIMoS node (the only part of himos_core that imports rclpy).

* :mod:`.topics`   the topic table: name, type and QoS of every topic, one source for publishers,
  subscribers and the recorder
* :mod:`.common`   QoS profiles, parameter checks, :class:`~.common.BackgroundSpin`, ``run_node``
* :mod:`.convert`  core dataclasses <-> messages (poses, times, observations, grids)
* :mod:`.lockstep` the lockstep handshake (GraphMember, start blockers)
* :mod:`.env`      DDS discovery defaults
"""
