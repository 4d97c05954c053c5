# Tests of the driver layer: registry, simulated wearer and camera, replay of recordings.
ego4o_add_test(test_drv_registry LABEL unit LIBS ego4o_drivers)
ego4o_add_test(test_drv_sim LABEL unit LIBS ego4o_drivers)
ego4o_add_test(test_drv_camera LABEL unit LIBS ego4o_drivers)
ego4o_add_test(test_drv_replay LABEL unit LIBS ego4o_drivers)
ego4o_add_test(test_drv_sim_replay LABEL integration LIBS ego4o_drivers)
ego4o_add_test(test_drv_sim_mocap LABEL data LIBS ego4o_drivers)
