/*
 * Compile-and-run check of cdpr_wire.h (run by .ci/run):
 *   gcc -std=c11 -Wall -Wextra -Werror -pedantic cdpr_wire_check.c -o check && ./check
 * The layout is checked at compile time by the header's _Static_asserts; this program seals
 * the reference frames of docs/ipc.md ("Reference vectors") with the header's own CRC and
 * compares them with the documented CRCs, which the Rust side (crc32fast,
 * tests/reference_vectors.rs) and the Python drive (zlib) check as well.
 */
#include <stdio.h>
#include <string.h>

#include "cdpr_wire.h"

#define REF_CONFIG_HASH 0x95305152db29d3c5ull

static void header(cdpr_frame_header *h, uint16_t kind, uint64_t session, uint64_t seq,
                   uint64_t t_ns) {
    h->version = CDPR_WIRE_VERSION;
    h->kind = kind;
    h->session_id = session;
    h->seq = seq;
    h->t_mono_ns = t_ns;
    h->config_hash = REF_CONFIG_HASH;
}

static int expect(const char *what, uint32_t got, uint32_t want) {
    if (got != want) {
        printf("FAIL %s: crc %08x, documented %08x\n", what, (unsigned)got, (unsigned)want);
        return 1;
    }
    printf("ok   %s: crc %08x\n", what, (unsigned)got);
    return 0;
}

int main(void) {
    int fails = 0;
    const uint16_t one = 1;
    uint8_t first;
    memcpy(&first, &one, 1);
    if (first != 1) {
        printf("FAIL: not a little-endian host\n");
        return 1;
    }
    fails += expect("crc32(\"123456789\")", cdpr_crc32_update(0u, "123456789", 9), 0xCBF43926u);

    cdpr_encoder_sample s;
    memset(&s, 0, sizeof s);
    header(&s.header, CDPR_KIND_ENCODER_SAMPLE, 0x0123456789abcdefull, 42, 1000000007ull);
    s.header.flags = CDPR_FLAG_TENSION_MEASURED;
    s.n_cables = 4;
    s.drive_state = CDPR_DRIVE_NOMINAL;
    for (int i = 0; i < 4; i++) {
        s.angle_rad[i] = 0.125 * (i + 1);
        s.rate_rad_s[i] = -0.5 * (i + 1);
        s.tension_n[i] = 1000.0 + i;
        s.torque_nm[i] = 150.25 + i;
    }
    cdpr_wire_seal(&s, sizeof s);
    fails += expect("EncoderSample", s.header.crc32, 0xc8a99460u);
    fails += !cdpr_wire_crc_ok(&s, sizeof s);
    s.angle_rad[11] = 1e-300; /* an unused slot is covered too */
    fails += cdpr_wire_crc_ok(&s, sizeof s);

    cdpr_tension_command c;
    memset(&c, 0, sizeof c);
    header(&c.header, CDPR_KIND_TENSION_COMMAND, 0xfedcba9876543210ull, 7, 2000000000ull);
    c.mode = CDPR_CMD_HOLD;
    c.n_cables = 4;
    c.answers_seq = 41;
    for (int i = 0; i < 4; i++) {
        c.tension_n[i] = 500.0 + i;
        c.torque_nm[i] = 75.5 + i;
    }
    cdpr_wire_seal(&c, sizeof c);
    fails += expect("TensionCommand", c.header.crc32, 0xf91649deu);

    cdpr_supervisor_status st;
    memset(&st, 0, sizeof st);
    header(&st.header, CDPR_KIND_SUPERVISOR_STATUS, 0xfedcba9876543210ull, 8, 2000000500ull);
    st.mode = CDPR_SUP_MONITOR;
    st.detected_cable = -1;
    st.plan_kind = CDPR_PLAN_NONE;
    st.n_cables = 4;
    st.ready_mask = 0xFu;
    st.alarm_flags = CDPR_ALARM_STALE_SAMPLES | CDPR_ALARM_DRIVE_DEAD;
    const uint8_t kinds[4] = {2, 2, 3, 4};
    for (int i = 0; i < 4; i++) {
        st.readiness_kind[i] = kinds[i];
        st.margin[i] = 0.5 * (i + 1);
    }
    st.invalid_samples = 1;
    st.gaps = 2;
    st.duplicates = 3;
    st.deadline_misses = 4;
    st.commands_sent = 5;
    const double pose[4][3] = {
        {0.25, -0.5, 1.75}, {0.125, 0.0, -0.0625}, {0.0, 0.0, 0.5}, {-0.25, 0.125, 1.0}};
    for (int k = 0; k < 3; k++) {
        st.position_m[k] = pose[0][k];
        st.velocity_m_s[k] = pose[1][k];
        st.orientation_rad[k] = pose[2][k];
        st.angular_rate_rad_s[k] = pose[3][k];
    }
    cdpr_wire_seal(&st, sizeof st);
    fails += expect("SupervisorStatus", st.header.crc32, 0xd246465eu);

    if (fails) {
        printf("%d check(s) failed\n", fails);
        return 1;
    }
    printf("cdpr_wire.h: layout and reference CRCs ok\n");
    return 0;
}
