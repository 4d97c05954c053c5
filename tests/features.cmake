# Tests of pipeline/features (ego4o_features): layout and parts, statistics, mirroring, the 263-d features
# on synthetic motion (unit) and against the HumanML3D reference files in ../shared/data (data).
ego4o_add_test(test_features_layout LABEL unit LIBS ego4o_features)
ego4o_add_test(test_features_stats LABEL unit LIBS ego4o_features)
ego4o_add_test(test_features_mirror LABEL unit LIBS ego4o_features)
ego4o_add_test(test_features_humanml3d LABEL unit LIBS ego4o_features)
ego4o_add_test(test_features_golden LABEL data LIBS ego4o_features)
