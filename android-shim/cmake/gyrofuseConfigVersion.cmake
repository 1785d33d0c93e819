# Version of the gyrofuse CMake package. Keep PACKAGE_VERSION equal to the version in the root
# Cargo.toml ([workspace.package]); ffi/tests/hal_glue.rs checks it.
set(PACKAGE_VERSION "0.1.0")

# Before 1.0 a minor release may change the C ABI: a request is met by the same major and minor
# version at an equal or later patch. No version requested: any.
set(PACKAGE_VERSION_COMPATIBLE FALSE)
set(PACKAGE_VERSION_EXACT FALSE)
string(REPLACE "." ";" _gyrofuse_parts "${PACKAGE_VERSION}")
list(GET _gyrofuse_parts 0 _gyrofuse_major)
list(GET _gyrofuse_parts 1 _gyrofuse_minor)
if(NOT PACKAGE_FIND_VERSION)
    set(PACKAGE_VERSION_COMPATIBLE TRUE)
elseif(PACKAGE_FIND_VERSION_MAJOR EQUAL _gyrofuse_major
       AND PACKAGE_FIND_VERSION_MINOR EQUAL _gyrofuse_minor
       AND NOT PACKAGE_FIND_VERSION VERSION_GREATER PACKAGE_VERSION)
    set(PACKAGE_VERSION_COMPATIBLE TRUE)
endif()
if(PACKAGE_FIND_VERSION AND PACKAGE_FIND_VERSION VERSION_EQUAL PACKAGE_VERSION)
    set(PACKAGE_VERSION_EXACT TRUE)
endif()
unset(_gyrofuse_parts)
unset(_gyrofuse_major)
unset(_gyrofuse_minor)
