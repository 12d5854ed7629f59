add_library(arcapture STATIC
  files.c problems.c
  recording_writer.c session_manifest.c recording_reader.c recording_events.c recording_check.c recording_summary.c
  codec_jpeg.c codec_png.c codec_any.c hdr_file_exr.c hdr_file_radiance.c hdr_fusion.c hdr_fusion_linear.c hdr_intensity_map.c hdr_fuser.c bracketing.c bracket_replay.c source_v4l2.c recorder.c devices_v4l2.c frame_source.c video_reader_libav.c)
target_include_directories(arcapture PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(arcapture PUBLIC arcore
  PRIVATE PkgConfig::LIBAV PkgConfig::CJSON PkgConfig::TURBOJPEG PkgConfig::SPNG ZLIB::ZLIB OpenEXR::OpenEXRCore)
