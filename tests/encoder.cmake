# ego4o_capture: IMU setups, tokens, the multi-modal encoder, the IMUPoser baseline, training and capture evaluation.
# All unit tests on tiny in-memory models and synthetic datasets (no data, seconds each).
ego4o_add_test(test_encoder_setups LABEL unit LIBS ego4o_capture)
# The mirror test synthesises IMUs from a motion and its mirror (the dataset builder's mirror_motion).
ego4o_add_test(test_encoder_inputs LABEL unit LIBS ego4o_capture ego4o_dataset ego4o_imu ego4o_features)
ego4o_add_test(test_encoder_model LABEL unit LIBS ego4o_capture)
ego4o_add_test(test_encoder_train LABEL unit LIBS ego4o_capture)
ego4o_add_test(test_encoder_eval LABEL unit LIBS ego4o_capture)
ego4o_add_test(test_baseline LABEL unit LIBS ego4o_capture)
# The daemon's libtorch estimator (daemon/capture_estimator.cpp, compiled in): tail decoding, incremental vs naive.
ego4o_add_test(test_capture_estimator LABEL unit LIBS ego4o_capture ego4o_stream)
target_sources(test_capture_estimator PRIVATE ${PROJECT_SOURCE_DIR}/daemon/capture_estimator.cpp)
# ego4o_refine: the runtime refinement's energy, gradient and L-BFGS, and the refined capture evaluation.
ego4o_add_test(test_refine LABEL unit LIBS ego4o_capture ego4o_refine)
