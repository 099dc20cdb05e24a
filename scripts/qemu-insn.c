/*
 * A QEMU TCG plugin that counts the guest instructions executed by a user-mode process and
 * prints the total to stderr at exit ("insns: N"): the Pi projection's counter
 * (scripts/pi-instructions.sh, docs/detector.md "Pi projection"). Debian's qemu-user has
 * plugin support but ships no plugins; this is the counting part of QEMU's own
 * tests/plugin/insn.c, declared against the plugin ABI directly so that it builds without
 * QEMU's headers (QEMU 7.2's plugin API version 1; newer QEMUs accept version 1 plugins up to
 * their minimum version, QEMU_PLUGIN_MIN_VERSION).
 *
 *   gcc -shared -fPIC -O2 -o qemu-insn.so scripts/qemu-insn.c
 *   qemu-arm -plugin ./qemu-insn.so ./program
 *   qemu-arm -plugin ./qemu-insn.so,blocks=FILE ./program
 *
 * The count is an inline add per translated block (the block's instruction count, added each
 * time the block runs), not atomic: exact for single-threaded guests such as `follower bench`.
 *
 * With `blocks=FILE` it also writes, at exit, one line per translated block that ran:
 * "GUEST_ADDRESS INSTRUCTIONS EXECUTIONS" (hexadecimal address, the block's instruction count,
 * how many times it ran; a block translated again appears again). scripts/pi-instructions.sh
 * maps the addresses to the binary's functions for a per-stage count.
 */
#include <inttypes.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef uint64_t qemu_plugin_id_t;
struct qemu_plugin_tb;
typedef struct qemu_info_t qemu_info_t;
enum qemu_plugin_op { QEMU_PLUGIN_INLINE_ADD_U64 };
typedef void (*qemu_plugin_vcpu_tb_trans_cb_t)(qemu_plugin_id_t id, struct qemu_plugin_tb *tb);
typedef void (*qemu_plugin_udata_cb_t)(qemu_plugin_id_t id, void *userdata);

extern void qemu_plugin_register_vcpu_tb_trans_cb(qemu_plugin_id_t id, qemu_plugin_vcpu_tb_trans_cb_t cb);
extern void qemu_plugin_register_vcpu_tb_exec_inline(struct qemu_plugin_tb *tb, enum qemu_plugin_op op,
                                                     void *ptr, uint64_t imm);
extern size_t qemu_plugin_tb_n_insns(const struct qemu_plugin_tb *tb);
extern uint64_t qemu_plugin_tb_vaddr(const struct qemu_plugin_tb *tb);
extern void qemu_plugin_register_atexit_cb(qemu_plugin_id_t id, qemu_plugin_udata_cb_t cb, void *userdata);

__attribute__((visibility("default"))) int qemu_plugin_version = 1;

static uint64_t insns;

/* One translated block, in blocks mode. */
struct block {
    uint64_t vaddr;
    uint64_t n_insns;
    uint64_t executions;
};

static const char *blocks_path;
static struct block **blocks;
static size_t n_blocks, cap_blocks;

static void tb_trans(qemu_plugin_id_t id, struct qemu_plugin_tb *tb)
{
    (void)id;
    size_t n = qemu_plugin_tb_n_insns(tb);
    qemu_plugin_register_vcpu_tb_exec_inline(tb, QEMU_PLUGIN_INLINE_ADD_U64, &insns, n);
    if (!blocks_path)
        return;
    struct block *b = calloc(1, sizeof *b);
    if (!b)
        return; /* out of memory: the total still counts, the block list misses this one */
    if (n_blocks == cap_blocks) {
        size_t cap = cap_blocks ? 2 * cap_blocks : 4096;
        struct block **grown = realloc(blocks, cap * sizeof *grown);
        if (!grown) {
            free(b);
            return;
        }
        blocks = grown;
        cap_blocks = cap;
    }
    b->vaddr = qemu_plugin_tb_vaddr(tb);
    b->n_insns = n;
    blocks[n_blocks++] = b;
    qemu_plugin_register_vcpu_tb_exec_inline(tb, QEMU_PLUGIN_INLINE_ADD_U64, &b->executions, 1);
}

static void at_exit(qemu_plugin_id_t id, void *p)
{
    (void)id;
    (void)p;
    fprintf(stderr, "insns: %" PRIu64 "\n", insns);
    if (!blocks_path)
        return;
    FILE *f = fopen(blocks_path, "w");
    if (!f) {
        fprintf(stderr, "qemu-insn: cannot write %s\n", blocks_path);
        return;
    }
    for (size_t i = 0; i < n_blocks; i++)
        if (blocks[i]->executions)
            fprintf(f, "%" PRIx64 " %" PRIu64 " %" PRIu64 "\n", blocks[i]->vaddr, blocks[i]->n_insns,
                    blocks[i]->executions);
    fclose(f);
}

__attribute__((visibility("default"))) int qemu_plugin_install(qemu_plugin_id_t id, const qemu_info_t *info,
                                                               int argc, char **argv)
{
    (void)info;
    for (int i = 0; i < argc; i++)
        if (strncmp(argv[i], "blocks=", 7) == 0)
            blocks_path = argv[i] + 7;
    qemu_plugin_register_vcpu_tb_trans_cb(id, tb_trans);
    qemu_plugin_register_atexit_cb(id, at_exit, NULL);
    return 0;
}
