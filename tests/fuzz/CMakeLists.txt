# The readers' fuzz harnesses (docs/fuzzing.md), one per reader of a user's file, from one source
# (fuzz_readers.cpp, VISGRASP_FUZZ_READER picks the reader):
# - fuzz_replay_READER, in every build: replays the seeds (seeds/READER) and every input a
#   fuzzer once found (regressions/READER) as the ctest Fuzz.Replay.READER;
# - fuzz_READER, the libFuzzer executables, in the fuzz build (VISGRASP_FUZZ: clang, ASan and
#   UBSan; make sanitize configures it), run by make fuzz and, briefly, by CI.
set(VISGRASP_FUZZ_READERS views middlebury calibration colmap config mesh urdf image ros)
set(index 0)
set(fuzzers)
foreach(reader IN LISTS VISGRASP_FUZZ_READERS)
  math(EXPR index "${index} + 1")
  add_executable(fuzz_replay_${reader} fuzz_readers.cpp replay_main.cpp)
  target_compile_definitions(fuzz_replay_${reader} PRIVATE VISGRASP_FUZZ_READER=${index})
  target_compile_options(fuzz_replay_${reader} PRIVATE -Wall -Wextra -Wpedantic)
  target_link_libraries(fuzz_replay_${reader} PRIVATE visgrasp::visgrasp ZLIB::ZLIB)
  # The found inputs must end as the contract says; the seeds must also read without an error.
  # (regressions/READER may not exist yet: the replay skips a missing folder.)
  set(dirs ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${reader}
    --valid ${CMAKE_CURRENT_SOURCE_DIR}/seeds/${reader})
  add_test(NAME Fuzz.Replay.${reader} COMMAND fuzz_replay_${reader} ${dirs})
  set_tests_properties(Fuzz.Replay.${reader} PROPERTIES TIMEOUT 300)
  if(VISGRASP_FUZZ)
    add_executable(fuzz_${reader} fuzz_readers.cpp)
    target_compile_definitions(fuzz_${reader} PRIVATE VISGRASP_FUZZ_READER=${index})
    target_compile_options(fuzz_${reader} PRIVATE -fsanitize=fuzzer -Wall -Wextra)
    target_link_options(fuzz_${reader} PRIVATE -fsanitize=fuzzer)
    target_link_libraries(fuzz_${reader} PRIVATE visgrasp::visgrasp ZLIB::ZLIB)
    list(APPEND fuzzers fuzz_${reader})
  endif()
endforeach()
if(VISGRASP_FUZZ)
  add_custom_target(visgrasp_fuzzers DEPENDS ${fuzzers})
endif()
