# Tests of pipeline/model (the VQ-VAE). Each runs in seconds with 1-2 torch threads.
ego4o_add_test(test_vqvae_config LABEL unit LIBS ego4o_model)
ego4o_add_test(test_vqvae_modules LABEL unit LIBS ego4o_model)
ego4o_add_test(test_vqvae_train LABEL unit LIBS ego4o_model)
ego4o_add_test(test_train_support LABEL unit LIBS ego4o_model)
ego4o_add_test(test_vqvae_recover LABEL data LIBS ego4o_model)
