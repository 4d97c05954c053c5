# pipeline/mocap: importers (unit tests on tests/fixtures/mocap) and the whole shared data (data).
ego4o_add_test(test_mocap_asf_amc LABEL unit LIBS ego4o_mocap)
ego4o_add_test(test_mocap_bvh LABEL unit LIBS ego4o_mocap)
ego4o_add_test(test_mocap_expmap LABEL unit LIBS ego4o_mocap)
ego4o_add_test(test_mocap_retarget LABEL unit LIBS ego4o_mocap)
ego4o_add_test(test_mocap_data LABEL data LIBS ego4o_mocap nlohmann_json::nlohmann_json)
