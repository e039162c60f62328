/* The test hosts' reading of an unpacked FMU's GUID. */
#ifndef QUADCOSIM_TEST_GUID_H
#define QUADCOSIM_TEST_GUID_H

#include <stdio.h>
#include <string.h>

/* The guid attribute of the model description in `folder`, into guid; 0 if there is none. */
static inline int read_guid(const char *folder, char *guid, size_t size) {
    char path[4096], text[65536];
    const char *start, *end;
    size_t n;
    FILE *file;
    snprintf(path, sizeof path, "%s/modelDescription.xml", folder);
    file = fopen(path, "rb");
    if (!file) return 0;
    n = fread(text, 1, sizeof text - 1, file);
    fclose(file);
    text[n] = '\0';
    start = strstr(text, " guid=\"");
    if (!start) return 0;
    start += 7;
    end = strchr(start, '"');
    if (!end || (size_t)(end - start) >= size) return 0;
    memcpy(guid, start, (size_t)(end - start));
    guid[end - start] = '\0';
    return 1;
}

#endif
