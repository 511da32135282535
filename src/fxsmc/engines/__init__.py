"""Other engines that integrate a plant: MuJoCo (:mod:`fxsmc.engines.mujoco`, extra ``mujoco``)."""
