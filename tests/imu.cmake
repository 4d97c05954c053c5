# ego4o_imu: synthetic IMUs and the noise model; all unit tests (analytic motions, no data).
ego4o_add_test(test_imu_synthesis LABEL unit LIBS ego4o_imu)
ego4o_add_test(test_imu_resample LABEL unit LIBS ego4o_imu)
ego4o_add_test(test_imu_noise LABEL unit LIBS ego4o_imu)
