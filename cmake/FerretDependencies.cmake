# Finds every third-party dependency. Each one comes from a Debian 12 package; a missing one
# stops the configure step with the package to install (scripts/install-deps.sh installs all).

macro(ferret_require name apt_package)
  find_package(${name} ${ARGN} QUIET)
  if(NOT ${name}_FOUND)
    message(FATAL_ERROR
      "ferret: ${name} not found. Install the Debian package '${apt_package}' "
      "(or run scripts/install-deps.sh, which installs everything ferret needs).")
  endif()
endmacro()

set(THREADS_PREFER_PTHREAD_FLAG ON)
find_package(Threads REQUIRED)

ferret_require(Protobuf libprotobuf-dev)
ferret_require(gRPC "libgrpc++-dev and protobuf-compiler-grpc" CONFIG)
find_program(FERRET_GRPC_CPP_PLUGIN grpc_cpp_plugin)
if(NOT FERRET_GRPC_CPP_PLUGIN)
  message(FATAL_ERROR "ferret: grpc_cpp_plugin not found. Install 'protobuf-compiler-grpc'.")
endif()
if(NOT Protobuf_PROTOC_EXECUTABLE)
  message(FATAL_ERROR "ferret: protoc not found. Install 'protobuf-compiler'.")
endif()

ferret_require(Eigen3 libeigen3-dev 3.4 NO_MODULE)
ferret_require(fmt libfmt-dev)
ferret_require(spdlog libspdlog-dev)
ferret_require(absl libabsl-dev CONFIG)
ferret_require(SQLite3 libsqlite3-dev)
ferret_require(OpenSSL libssl-dev)  # SHA-256 and constant-time compares of bearer tokens
ferret_require(zstd libzstd-dev CONFIG)
ferret_require(CLI11 libcli11-dev CONFIG)
ferret_require(yaml-cpp libyaml-cpp-dev CONFIG)
ferret_require(prometheus-cpp prometheus-cpp-dev CONFIG)  # ferretd --metrics-listen
ferret_require(nlohmann_json nlohmann-json3-dev CONFIG)
# The PostgreSQL session store (ferretd --store postgresql://...); libpqxx 6.4 ships a .pc only.
find_package(PkgConfig REQUIRED)
pkg_check_modules(PQXX QUIET IMPORTED_TARGET libpqxx libpq)
if(NOT PQXX_FOUND)
  message(FATAL_ERROR
    "ferret: libpqxx not found. Install the Debian package 'libpqxx-dev' "
    "(or run scripts/install-deps.sh, which installs everything ferret needs).")
endif()
ferret_require(OpenCV libopencv-dev COMPONENTS core imgproc imgcodecs features2d calib3d dnn)
# Only the PCL components perception uses; each pulls fewer headers than the whole of PCL.
ferret_require(PCL libpcl-dev 1.13 COMPONENTS common kdtree search filters sample_consensus
               segmentation features registration io)

if(FERRET_BUILD_TESTS)
  ferret_require(GTest "libgtest-dev and libgmock-dev")
  ferret_require(benchmark libbenchmark-dev)
endif()
