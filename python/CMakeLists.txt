# The Python package cdkf: the extension module _cdkf (src/) and the package's Python files
# (cdkf/), laid out in build/python/cdkf/ so that PYTHONPATH=build/python imports it, and installed
# by `cmake --install` into the interpreter's site-packages.
pybind11_add_module(_cdkf src/module.cpp src/convert.cpp src/inputs.cpp)
target_link_libraries(_cdkf PRIVATE cdkf_client_lib cdkf_version)
# A conversion that fails names the argument and its type instead of "#define ... for details".
target_compile_definitions(_cdkf PRIVATE PYBIND11_DETAILED_ERROR_MESSAGES)
set(CDKF_PYTHON_PACKAGE_DIR ${CMAKE_BINARY_DIR}/python/cdkf)
set_target_properties(_cdkf PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CDKF_PYTHON_PACKAGE_DIR})

# The Python files, copied at configure time (an edit reconfigures).
set(CDKF_PYTHON_FILES __init__.py _errors.py _arrays.py _history.py _cdkf.pyi py.typed)
foreach(f ${CDKF_PYTHON_FILES})
  configure_file(cdkf/${f} ${CDKF_PYTHON_PACKAGE_DIR}/${f} COPYONLY)
endforeach()

# site-packages relative to the install prefix: Debian's interpreter reads
# PREFIX/lib/python3.X/dist-packages for PREFIX=/usr/local (its posix_local scheme).
if(NOT DEFINED CDKF_PYTHON_INSTALL_DIR)
  execute_process(
    COMMAND ${CDKF_PYTHON} -c
            "import sysconfig; p = sysconfig.get_path('platlib', vars={'platbase': '@', 'base': '@'}); print(p.replace('@/local/', '').replace('@/', ''))"
    OUTPUT_VARIABLE CDKF_PYTHON_INSTALL_DIR OUTPUT_STRIP_TRAILING_WHITESPACE)
  set(CDKF_PYTHON_INSTALL_DIR ${CDKF_PYTHON_INSTALL_DIR} CACHE STRING
      "Where cmake --install puts the cdkf package, relative to the prefix")
endif()
install(TARGETS _cdkf LIBRARY DESTINATION ${CDKF_PYTHON_INSTALL_DIR}/cdkf)
foreach(f ${CDKF_PYTHON_FILES})
  install(FILES cdkf/${f} DESTINATION ${CDKF_PYTHON_INSTALL_DIR}/cdkf)
endforeach()
