# The volume component arrives with its own issue; nothing to build yet.
