ego4o_add_test(test_dataset LABEL unit LIBS ego4o_dataset)
