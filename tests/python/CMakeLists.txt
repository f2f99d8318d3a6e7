# The Python module's tests (pytest), against the build tree's package (build/python).
add_test(NAME python_module_test
         COMMAND ${M3P_PYTHON_EXECUTABLE} -B -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/test_m3p.py)
set_tests_properties(python_module_test PROPERTIES
                     TIMEOUT 300 ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;M3P_EXECUTABLE=$<TARGET_FILE:m3p>")
