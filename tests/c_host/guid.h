/* The test hosts' reading of an unpacked FMU's GUID (FMI 2.0) or instantiation token (FMI 3.0). */
#ifndef QUADCOSIM_TEST_GUID_H
#define QUADCOSIM_TEST_GUID_H

#include <stdio.h>
#include <string.h>

/* The attribute `name` (guid or instantiationToken) of the model description in `folder`, into guid; 0 if there is
   none. */
static inline int read_guid(const char *folder, const char *name, char *guid, size_t size) {
    char pattern[64];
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
    snprintf(pattern, sizeof pattern, " %s=\"", name);
    start = strstr(text, pattern);
    if (!start) return 0;
    start += strlen(pattern);
    end = strchr(start, '"');
    if (!end || (size_t)(end - start) >= size) return 0;
    memcpy(guid, start, (size_t)(end - start));
    guid[end - start] = '\0';
    return 1;
}

#endif
