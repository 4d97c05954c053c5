ego4o_add_test(test_dataset LABEL unit LIBS ego4o_dataset)
# The builder's path on every shared clip (skips without build/data): feature round trip, synthetic IMUs.
ego4o_add_test(test_dataset_shared LABEL data LIBS ego4o_dataset)
