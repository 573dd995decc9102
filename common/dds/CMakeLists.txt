# segway_dds: RAII owner of Fast DDS entities, QoS from XML profiles, counting listeners.
add_library(segway_dds participant.cpp network.cpp)
add_library(segway::dds ALIAS segway_dds)
target_include_directories(segway_dds PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
# OpenSSL: the PKI is checked before Fast DDS sees it, so that a bad document is refused with
# its name and the reason (Fast DDS 2.9.1 says only "initialization error").
find_package(OpenSSL REQUIRED)
target_link_libraries(segway_dds PUBLIC fastrtps fastcdr segway::logging PRIVATE OpenSSL::Crypto segway_warnings)
