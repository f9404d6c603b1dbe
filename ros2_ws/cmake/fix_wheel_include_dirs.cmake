# The ROS 2 wheels on PyPI export their *__rosidl_generator_py targets with the include
# directories of the machine that built them (/opt/python/cp3XX-...). CMake refuses to
# generate with a non-existent include path, so point them at this interpreter's Python
# and NumPy headers. A full ROS install has valid paths and is left untouched.
find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module NumPy)
get_directory_property(_imported IMPORTED_TARGETS)
foreach(_target IN LISTS _imported)
  if(_target MATCHES "__rosidl_generator_py$")
    get_target_property(_dirs ${_target} INTERFACE_INCLUDE_DIRECTORIES)
    set(_valid TRUE)
    foreach(_dir IN LISTS _dirs)
      if(NOT EXISTS "${_dir}")
        set(_valid FALSE)
      endif()
    endforeach()
    if(NOT _valid)
      set_target_properties(${_target} PROPERTIES
        INTERFACE_INCLUDE_DIRECTORIES "${Python3_INCLUDE_DIRS};${Python3_NumPy_INCLUDE_DIRS}")
    endif()
  endif()
endforeach()
