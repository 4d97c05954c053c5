# Tests of the streaming front half: ring buffers, resampling, calibration, tokens, wire schema, recordings.
ego4o_add_test(test_ringbuffer LABEL unit LIBS ego4o_stream)
ego4o_add_test(test_resampler LABEL unit LIBS ego4o_stream)
ego4o_add_test(test_seq_tracker LABEL unit LIBS ego4o_stream)
ego4o_add_test(test_calibration LABEL unit LIBS ego4o_stream)
ego4o_add_test(test_tokenizer LABEL unit LIBS ego4o_stream)
ego4o_add_test(test_recording LABEL unit LIBS ego4o_recording)
ego4o_add_test(test_proto LABEL unit LIBS ego4o_proto)
