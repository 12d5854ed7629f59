/* arlux: one program, subcommands. */
#include "cli.h"

#include "arcore.h"

#include <stdio.h>
#include <string.h>

static const ar_command *const commands[] = {&ar_cmd_devices, &ar_cmd_record, &ar_cmd_import, &ar_cmd_info, &ar_cmd_check, &ar_cmd_synth, &ar_cmd_sh,
                                             &ar_cmd_lights, &ar_cmd_track, &ar_cmd_board,
                                             &ar_cmd_fuse, &ar_cmd_hdr, &ar_cmd_calib, &ar_cmd_render, &ar_cmd_replay, &ar_cmd_run, &ar_cmd_bench};
#define N_COMMANDS (sizeof commands / sizeof commands[0])

static void print_help(void) {
  printf("arlux %s: live-camera augmented reality lit by the room's real light\n\n"
         "usage: arlux [-v|-q] COMMAND [ARGS]   (arlux COMMAND --help for its options)\n\n"
         "commands:\n",
         ARLUX_VERSION);
  for (size_t i = 0; i < N_COMMANDS; i++)
    printf("  %-8s %s\n", commands[i]->name, commands[i]->summary);
  printf("  %-8s %s\n\nglobal options: --version, -v (more messages), -q (errors only), "
         "--json (per command)\n",
         "help", "this list");
}

int main(int argc, char **argv) {
  ar_cli_messages_begin();
  int i = 1;
  for (; i < argc && argv[i][0] == '-'; i++) {
    if (strcmp(argv[i], "--version") == 0) {
      printf("arlux %s\n", ARLUX_VERSION);
      return EXIT_OK;
    } else if (strcmp(argv[i], "-v") == 0) {
      ar_log_set_level(ar_log_get_level() < AR_LOG_DEBUG ? ar_log_get_level() + 1 : AR_LOG_DEBUG);
    } else if (strcmp(argv[i], "-q") == 0) {
      ar_cli_quiet = true;
      ar_log_set_level(AR_LOG_ERROR);
    } else if (strcmp(argv[i], "-h") == 0 || strcmp(argv[i], "--help") == 0) {
      print_help();
      return EXIT_OK;
    } else {
      fprintf(stderr, "arlux: unknown option '%s' (try 'arlux help')\n", argv[i]);
      return EXIT_USAGE;
    }
  }
  if (i == argc) {
    fprintf(stderr, "arlux: no command given (try 'arlux help')\n");
    return EXIT_USAGE;
  }
  const char *name = argv[i];
  if (strcmp(name, "help") == 0) {
    if (i + 1 < argc)
      for (size_t c = 0; c < N_COMMANDS; c++)
        if (strcmp(argv[i + 1], commands[c]->name) == 0) {
          fputs(commands[c]->usage, stdout);
          return EXIT_OK;
        }
    print_help();
    return EXIT_OK;
  }
  for (size_t c = 0; c < N_COMMANDS; c++)
    if (strcmp(name, commands[c]->name) == 0) return commands[c]->run(argc - i, argv + i);
  fprintf(stderr, "arlux: unknown command '%s' (try 'arlux help')\n", name);
  return EXIT_USAGE;
}
