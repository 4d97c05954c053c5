# One target per module; core, mocap, features, imu and stream have neither libtorch nor ZeroMQ in them.
add_subdirectory(core)
add_subdirectory(mocap)     # ego4o_mocap: ASF/AMC, BVH, exp-map CSV importers; retargeting to SMPL-22
add_subdirectory(features)  # ego4o_features: HumanML3D 263-d features and their inverse
add_subdirectory(imu)       # ego4o_imu: synthetic IMUs and the sensor noise model
add_subdirectory(dataset)   # ego4o_dataset: windows, splits, manifest, binary tensors
add_subdirectory(model)     # ego4o_model: libtorch VQ-VAE (part-aware and holistic)
add_subdirectory(refine)    # ego4o_refine: L-BFGS refinement of the latent against the IMUs
add_subdirectory(capture)   # ego4o_capture: multi-modal encoder, baseline, capture evaluation
add_subdirectory(stream)    # ego4o_stream: ring buffers, resampling, calibration, tokenizer
