d3p_test(export SOURCES runtime_math_test.cc DEPS d3p_export_core)
